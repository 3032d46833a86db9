// cmu_manifest.h: a training manifest for the paper's CMU styles (subjects
// 137 and 142) from BVH files a user has fetched (scripts/fetch_cmu_styles.sh).
//
//   std::vector<mg::CmuTrial> trials;
//   mg::cmu_trials_parse(tsv_text, &trials);         // data/cmu/WANTED_STYLE_TRIALS.tsv
//   mg::CmuManifestOptions o;  o.dir = "cmu";  o.skeleton_dir = "data/skeletons";
//   mg::CmuManifest m;
//   mg::cmu_manifest_make(trials, o, &m);            // m.tsv: what `mg data build --manifest` reads
#pragma once

#include <string>
#include <vector>

#include "status.h"

namespace mg {

// One CMU trial of WANTED_STYLE_TRIALS.tsv (its first five columns).
struct CmuTrial {
  std::string subject, trial, label, description, role;
  std::string file_name() const { return subject + "_" + trial + ".bvh"; }
};
Status cmu_trials_parse(const std::string& tsv, std::vector<CmuTrial>* out);

// The paper's walking styles (role "train-walk"), as the authors' 28-class
// list has them: Singingintherainjump is left out (it is jumps, not a walk).
bool cmu_paper_style(const CmuTrial& t);
// A label spelled as a style name: "GanglyTeen" -> "gangly-teen", "Painfulleftknee" -> "painful-left-knee".
std::string cmu_style_name(const std::string& label);

struct CmuManifestOptions {
  std::string dir;           // where the BVH files are (searched recursively for SS_TT.bvh)
  std::string skeleton_dir;  // canonical.tsv and the joint maps
  std::string out_dir;       // the manifest's folder: its file column is relative to it (default: dir)
  double test_share = 0.2;   // the last part of each trial held out as test
  int max_entries = 200000;  // directory entries searched at most
};

struct CmuManifest {
  std::string tsv;
  struct Row {
    CmuTrial trial;
    std::string style, file, skeleton;  // file: as written (relative to out_dir)
    int frames = 0, first = 0, cut = 0;  // train [first, cut), test [cut, frames)
    double fps = 0;
  };
  std::vector<Row> rows;
  std::vector<std::string> missing;  // "137_08 (Chicken)": not found under dir
  std::vector<std::string> refused;  // a file found but not usable, with the reason
  std::string report() const;        // the table mg prints
};

// Finds each paper-style trial's BVH under o.dir, picks the joint map whose
// joints it has, and holds the last test_share of it out (frame 0, cgspeed's
// T-pose, is skipped). Fails only when nothing usable is found.
Status cmu_manifest_make(const std::vector<CmuTrial>& trials, const CmuManifestOptions& o, CmuManifest* out);

}  // namespace mg
