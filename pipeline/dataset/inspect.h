// `ego4o dataset inspect`: counts, durations per description, statistics and a sanity report.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace ego4o::dataset {

struct Dataset;

// The report as JSON (the --json output); sanity problems are listed under "problems".
nlohmann::json inspect_dataset(const Dataset& d);

// Human-readable form of the same report.
std::string format_inspection(const nlohmann::json& report);

}  // namespace ego4o::dataset
