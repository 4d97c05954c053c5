// The 24 evaluation setups of the seed's Table 5 plus "all five"; parsing and naming.
#include "pipeline/capture/imu_setups.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <stdexcept>

namespace ego4o::capture {

namespace {

using core::ImuLocation;
using core::ImuMask;

constexpr ImuMask bit(ImuLocation l) { return ImuMask{1} << core::index_of(l); }

// The order locations appear in Table 5's names (LW+RW+LP, LW+LP+H, RW+RP+H ...).
constexpr std::array<ImuLocation, core::kNumImuLocations> kNameOrder = {
    ImuLocation::LW, ImuLocation::RW, ImuLocation::LP, ImuLocation::RP, ImuLocation::H};

std::string upper_trimmed(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  std::string out(s.substr(b, e - b));
  for (auto& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::vector<ImuSetup> make_paper() {
  // Table 5's rows, verbatim (seed supplement §7).
  const char* rows[] = {"H",        "LP",    "LP+H",    "LP+RP", "LW",      "LW+H",     "LW+LP",    "LW+LP+H",
                        "LW+LP+RP", "LW+RP", "LW+RP+H", "LW+RW", "LW+RW+H", "LW+RW+LP", "LW+RW+RP", "RP",
                        "RP+H",     "RW",    "RW+H",    "RW+LP", "RW+LP+H", "RW+LP+RP", "RW+RP",    "RW+RP+H"};
  std::vector<ImuSetup> out;
  for (const char* r : rows) out.push_back(parse_setup(r));
  return out;
}

}  // namespace

int sensor_count(ImuMask mask) { return std::popcount(mask & core::kAllImus); }

std::string setup_name(ImuMask mask) {
  mask &= core::kAllImus;
  if (mask == core::kAllImus) return "all";
  if (mask == 0) return "none";
  std::string out;
  for (ImuLocation l : kNameOrder) {
    if (mask & bit(l)) {
      if (!out.empty()) out += '+';
      out += core::kImuLocationCodes[core::index_of(l)];
    }
  }
  return out;
}

ImuSetup parse_setup(std::string_view text) {
  const std::string t = upper_trimmed(text);
  if (t == "ALL" || t == "GLOBAL" || t == "ALL5") return all_five_setup();
  if (t.empty()) throw std::invalid_argument("IMU setup: empty");
  ImuMask mask = 0;
  size_t pos = 0;
  while (pos <= t.size()) {
    const size_t plus = std::min(t.find('+', pos), t.size());
    const std::string code = upper_trimmed(std::string_view(t).substr(pos, plus - pos));
    const auto loc = core::parse_imu_location(code);
    if (!loc) {
      throw std::invalid_argument("IMU setup '" + std::string(text) + "': unknown location '" + code +
                                  "' (expected H, LW, RW, LP, RP joined by '+', or 'all')");
    }
    if (mask & bit(*loc)) throw std::invalid_argument("IMU setup '" + std::string(text) + "': '" + code + "' twice");
    mask |= bit(*loc);
    pos = plus + 1;
  }
  return {setup_name(mask), mask};
}

std::vector<ImuSetup> parse_setups(std::string_view text) {
  std::vector<ImuSetup> out;
  auto add = [&](const ImuSetup& s) {
    if (std::none_of(out.begin(), out.end(), [&](const ImuSetup& o) { return o.mask == s.mask; })) out.push_back(s);
  };
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = upper_trimmed(text.substr(pos, comma - pos));
    if (item == "PAPER" || item == "24") {
      for (const auto& s : paper_setups()) add(s);
    } else if (item == "TRAIN" || item == "25") {
      for (const auto& s : training_setups()) add(s);
    } else if (!item.empty()) {
      add(parse_setup(item));
    }
    pos = comma + 1;
  }
  if (out.empty()) throw std::invalid_argument("IMU setups '" + std::string(text) + "': none given");
  return out;
}

const std::vector<ImuSetup>& paper_setups() {
  static const std::vector<ImuSetup> setups = make_paper();
  return setups;
}

ImuSetup all_five_setup() { return {"all", core::kAllImus}; }

const std::vector<ImuSetup>& training_setups() {
  static const std::vector<ImuSetup> setups = [] {
    auto s = paper_setups();
    s.push_back(all_five_setup());
    return s;
  }();
  return setups;
}

bool is_paper_setup(ImuMask mask) {
  const auto& p = paper_setups();
  return std::any_of(p.begin(), p.end(), [&](const ImuSetup& s) { return s.mask == (mask & core::kAllImus); });
}

}  // namespace ego4o::capture
