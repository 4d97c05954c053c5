// The dataset builder's clip loader on the shipped importers: import, retarget, describe.
#include <filesystem>
#include <stdexcept>

#include "pipeline/dataset/builder.h"
#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/retarget.h"

namespace ego4o::dataset {

namespace fs = std::filesystem;

LoadedClip load_clip(const SourceFile& file) {
  LoadedClip c;
  if (file.format == SourceFormat::kAmc && file.asf_path.empty()) {
    throw std::runtime_error(file.path +
                             ": no .asf skeleton found for it (<subject>.asf beside it, in asf/, or one or two "
                             "folders up; docs/DATA.md)");
  }
  const mocap::SourceMotion src =
      file.format == SourceFormat::kAmc ? mocap::load_amc(file.asf_path, file.path) : mocap::load_motion(file.path);
  c.motion = mocap::retarget(src);
  const auto desc = mocap::Descriptions::for_file(file.path);
  if (desc) {
    c.description = desc->description;
    c.text = desc->text;
  }
  if (c.description.empty()) {
    // The exp-map set (and any folder without descriptions.tsv) is described by its action folder.
    c.description = fs::path(file.path).parent_path().filename().string();
  }
  return c;
}

}  // namespace ego4o::dataset
