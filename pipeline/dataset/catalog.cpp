// Source discovery, de-duplication and subject-wise splitting.
#include "pipeline/dataset/catalog.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <stdexcept>

namespace ego4o::dataset {

namespace fs = std::filesystem;

std::string format_name(SourceFormat f) {
  switch (f) {
    case SourceFormat::kAmc:
      return "amc";
    case SourceFormat::kBvh:
      return "bvh";
    case SourceFormat::kExpmapCsv:
      return "expmap-csv";
  }
  return "?";
}

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool contains(const std::string& hay, const std::string& needle) { return hay.find(needle) != std::string::npos; }

// Subject and trial from the path, per corpus naming (data README).
void name_source(SourceFile& f) {
  const fs::path p(f.path);
  const std::string stem = p.stem().string();
  const std::string lp = lower(p.generic_string());
  static const std::regex cmu_trial(R"((\d{2,3})_(\d{2}))");
  static const std::regex hdm_actor(R"(HDM_([a-z]{2})_)");
  std::smatch m;
  if (f.format == SourceFormat::kExpmapCsv) {
    f.corpus = "expmap";
    const std::string split_dir = p.parent_path().parent_path().filename().string();  // train|test
    f.subject = "expmap-" + split_dir;
    f.trial = "expmap:" + split_dir + "/" + p.parent_path().filename().string() + "/" + stem;
  } else if (std::regex_search(stem, m, hdm_actor)) {
    f.corpus = "hdm05";
    f.subject = "hdm05-" + m[1].str();
    f.trial = "hdm05:" + stem;
  } else if (contains(lp, "bandai")) {
    f.corpus = "bandai";
    f.subject = "bandai";
    f.trial = "bandai:" + stem;
  } else if (contains(lp, "smpl22-template")) {
    f.corpus = "smpl-template";
    f.subject = "smpl-template";
    f.trial = "smpl-template:" + stem;
  } else if (std::regex_search(stem, m, cmu_trial)) {
    f.corpus = "cmu";
    // Subjects print with at least two digits (cmu-07, cmu-131) as CMU names them.
    char subj[16];
    std::snprintf(subj, sizeof subj, "%02d", std::stoi(m[1].str()));
    f.subject = std::string("cmu-") + subj;
    f.trial = std::string("cmu:") + subj + "_" + m[2].str();
  } else {
    f.corpus = "other";
    f.subject = "other-" + p.parent_path().filename().string();
    f.trial = "other:" + p.generic_string();
  }
}

bool looks_like_expmap_row(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  if (!std::getline(in, line)) return false;
  return std::count(line.begin(), line.end(), ',') == 116;
}

void add_file(const fs::path& p, std::vector<SourceFile>& out) {
  const std::string ext = lower(p.extension().string());
  SourceFile f;
  f.path = p.string();
  if (ext == ".amc") {
    f.format = SourceFormat::kAmc;
    // The skeleton: <subject>.asf beside it (CMU) or asf/HDM_<actor>.asf one level up (HDM05).
    const std::string stem = p.stem().string();
    std::vector<fs::path> candidates;
    const auto us = stem.find('_');
    if (us != std::string::npos) candidates.push_back(p.parent_path() / (stem.substr(0, us) + ".asf"));
    std::smatch m;
    static const std::regex hdm(R"(HDM_([a-z]{2})_)");
    if (std::regex_search(stem, m, hdm)) {
      candidates.push_back(p.parent_path() / ("HDM_" + m[1].str() + ".asf"));
      candidates.push_back(p.parent_path().parent_path() / "asf" / ("HDM_" + m[1].str() + ".asf"));
    }
    for (const auto& c : candidates) {
      if (fs::exists(c)) {
        f.asf_path = c.string();
        break;
      }
    }
    if (f.asf_path.empty()) throw std::runtime_error(f.path + ": no matching .asf skeleton found beside it");
  } else if (ext == ".bvh") {
    f.format = SourceFormat::kBvh;
  } else if ((ext == ".txt" || ext == ".csv") && looks_like_expmap_row(p)) {
    f.format = SourceFormat::kExpmapCsv;
  } else {
    return;
  }
  name_source(f);
  out.push_back(std::move(f));
}

}  // namespace

std::vector<SourceFile> discover_sources(const std::vector<std::string>& inputs, std::vector<std::string>* notes) {
  std::vector<SourceFile> all;
  for (const auto& in : inputs) {
    const fs::path p(in);
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) {
      add_file(p, all);
    } else if (fs::is_directory(p, ec)) {
      std::vector<fs::path> files;
      for (const auto& e : fs::recursive_directory_iterator(p, fs::directory_options::follow_directory_symlink)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
      std::sort(files.begin(), files.end());
      for (const auto& f : files) add_file(f, all);
    } else {
      throw std::runtime_error(in + ": no such file or folder");
    }
  }
  // The SMPL template BVH is a rest-pose reference, not a performance.
  std::vector<SourceFile> out;
  std::map<std::string, size_t> by_trial;
  for (auto& f : all) {
    if (f.corpus == "smpl-template") {
      if (notes) notes->push_back(f.path + ": skipped (a skeleton template, not a motion)");
      continue;
    }
    auto it = by_trial.find(f.trial);
    if (it == by_trial.end()) {
      by_trial[f.trial] = out.size();
      out.push_back(f);
      continue;
    }
    SourceFile& kept = out[it->second];
    const bool prefer_new = f.format == SourceFormat::kAmc && kept.format != SourceFormat::kAmc;
    if (notes) {
      notes->push_back((prefer_new ? kept.path : f.path) + ": skipped, the same recording as " +
                       (prefer_new ? f.path : kept.path));
    }
    if (prefer_new) kept = f;
  }
  return out;
}

void assign_splits(std::vector<SourceFile>& files, const SplitOptions& opt) {
  if (opt.by != "subject" && opt.by != "file") throw std::invalid_argument("--split-by must be subject or file");
  const std::set<std::string> val(opt.val_subjects.begin(), opt.val_subjects.end());
  const std::set<std::string> eval_only(opt.eval_only_corpora.begin(), opt.eval_only_corpora.end());
  std::mt19937_64 rng(opt.seed ^ 0x5eed5eedULL);
  if (opt.by == "subject") {
    bool any_val = false;
    for (auto& f : files) {
      f.split = (val.count(f.subject) || eval_only.count(f.corpus)) ? "val" : "train";
      any_val |= f.split == "val" && !eval_only.count(f.corpus);
    }
    if (!any_val) {
      // None of the default held-out subjects is among the inputs: hold out whole subjects at random
      // until the requested share of files is reached.
      std::vector<std::string> subjects;
      for (const auto& f : files) {
        if (!eval_only.count(f.corpus)) subjects.push_back(f.subject);
      }
      std::sort(subjects.begin(), subjects.end());
      subjects.erase(std::unique(subjects.begin(), subjects.end()), subjects.end());
      std::shuffle(subjects.begin(), subjects.end(), rng);
      size_t held = 0;
      const size_t target = static_cast<size_t>(opt.val_fraction * static_cast<double>(files.size()) + 0.5);
      std::set<std::string> chosen;
      for (const auto& s : subjects) {
        if (held >= target || chosen.size() + 1 >= subjects.size()) break;
        chosen.insert(s);
        held += std::count_if(files.begin(), files.end(), [&](const SourceFile& f) { return f.subject == s; });
      }
      for (auto& f : files) {
        if (chosen.count(f.subject)) f.split = "val";
      }
    }
  } else {
    std::vector<size_t> idx;
    for (size_t i = 0; i < files.size(); ++i) {
      files[i].split = eval_only.count(files[i].corpus) ? "val" : "train";
      if (!eval_only.count(files[i].corpus)) idx.push_back(i);
    }
    std::shuffle(idx.begin(), idx.end(), rng);
    const size_t n_val = static_cast<size_t>(opt.val_fraction * static_cast<double>(idx.size()) + 0.5);
    for (size_t k = 0; k < n_val && k < idx.size(); ++k) files[idx[k]].split = "val";
  }
}

}  // namespace ego4o::dataset
