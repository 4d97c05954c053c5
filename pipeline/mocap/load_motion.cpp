// Format detection for load_motion() and the descriptions.tsv lookup (data README "Descriptions").

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/text.h"

namespace ego4o::mocap {

namespace fs = std::filesystem;

void check_import_size(const std::string& file, int line, long frames, int joints) {
  if (joints > kMaxJoints) {
    throw ParseError(file, line,
                     std::to_string(joints) + " joints; this importer takes at most " + std::to_string(kMaxJoints));
  }
  if (frames > kMaxJointFrames / std::max(joints, 1)) {
    throw ParseError(file, line,
                     std::to_string(frames) + " frames x " + std::to_string(joints) + " joints is more than the " +
                         std::to_string(kMaxJointFrames) +
                         " joint-frames one file may hold (docs/DATA.md); split the take");
  }
}

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Does the first non-empty line look like an exp-map row (only comma-separated numbers, 3 + 3k of them)?
bool looks_like_expmap_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string raw;
  std::vector<std::string_view> tok;
  while (std::getline(in, raw)) {
    const std::string_view line = text::trim(raw);
    if (line.empty()) continue;
    text::split_char(line, ',', tok);
    if (tok.size() < 6 || (tok.size() - 3) % 3 != 0) return false;
    double v;
    for (const auto& t : tok) {
      if (!text::parse_double(t, v)) return false;
    }
    return true;
  }
  return false;
}

}  // namespace

SourceMotion load_motion(const std::string& path, double fps_hint) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw std::runtime_error(
        path + (fs::exists(path, ec) ? ": not a regular file (a folder or a device?)" : ": no such file"));
  }
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".amc") {
    const auto asf = find_asf_for(path);
    if (!asf) throw std::runtime_error(path + ": no .asf skeleton found for this AMC (see find_asf_for)");
    return load_amc(*asf, path, fps_hint);
  }
  if (ext == ".bvh") return load_bvh(path, fps_hint);
  if ((ext == ".txt" || ext == ".csv") && looks_like_expmap_csv(path)) return load_expmap_csv(path, "", fps_hint);
  throw std::runtime_error(path + ": unknown motion format (expected .amc, .bvh or an exp-map .txt/.csv)");
}

Descriptions Descriptions::load(const std::string& tsv_path) {
  const std::string buf = text::read_file(tsv_path);
  text::LineReader r(buf, tsv_path);
  Descriptions d;
  d.path_ = tsv_path;
  std::string_view line;
  std::vector<std::string_view> col;
  while (r.next(line)) {
    if (text::trim(line).empty() || text::trim(line).front() == '#') continue;
    text::split_char(line, '\t', col);
    if (col.size() < 2) r.fail("expected stem<TAB>fps<TAB>description<TAB>text");
    Description e;
    e.stem = std::string(col[0]);
    if (e.stem.empty()) r.fail("empty stem");
    if (!col[1].empty()) {
      e.fps = text::need_double(r, col[1], "fps");
      if (!(e.fps >= kMinFileFps && e.fps <= kMaxFileFps)) r.fail("fps must be in [1, 1000]");
    }
    if (col.size() > 2) e.description = std::string(col[2]);
    if (col.size() > 3) e.text = std::string(col[3]);
    d.rows_.push_back(std::move(e));
  }
  std::sort(d.rows_.begin(), d.rows_.end(), [](const Description& a, const Description& b) { return a.stem < b.stem; });
  for (size_t i = 1; i < d.rows_.size(); ++i) {
    if (d.rows_[i].stem == d.rows_[i - 1].stem)
      throw ParseError(tsv_path, 0, "stem '" + d.rows_[i].stem + "' listed twice");
  }
  return d;
}

Descriptions Descriptions::find_near(const std::string& motion_path) {
  std::error_code ec;
  fs::path dir = fs::absolute(fs::path(motion_path), ec).parent_path();
  for (int up = 0; up < 16 && !dir.empty(); ++up) {
    const fs::path c = dir / "descriptions.tsv";
    if (fs::is_regular_file(c, ec)) return load(c.string());
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return {};
}

std::optional<Description> Descriptions::for_file(const std::string& motion_path) {
  const Descriptions d = find_near(motion_path);
  const Description* e = d.lookup(fs::path(motion_path).stem().string());
  if (!e) return std::nullopt;
  return *e;
}

const Description* Descriptions::lookup(const std::string& stem) const {
  auto it = std::lower_bound(rows_.begin(), rows_.end(), stem,
                             [](const Description& a, const std::string& s) { return a.stem < s; });
  return it != rows_.end() && it->stem == stem ? &*it : nullptr;
}

}  // namespace ego4o::mocap
