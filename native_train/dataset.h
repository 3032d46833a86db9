// dataset.h: labelled BVH files -> one training dataset file.
//
//   mg::Manifest m;           mg::manifest_load("data/manifest.tsv", &m);
//   mg::DatasetBuild b;       mg::dataset_build(m, mg::DatasetOptions(), &b, on_progress);
//   mg::file_write_atomic("build/bandai.mgdata", b.bytes);
//   mg::Dataset d;            mg::dataset_load(bytes, &d);
//
// The dataset file is safetensors (see shared/safetensors.h):
//   positions  F32 [N, J, 3]  root-relative joint positions (x, z minus the
//                             Hips' x, z of the same frame; y is height above the floor)
//   root       F32 [N, 3]     Hips ground trajectory (x, 0, z), metres
//   clip_start, clip_frames, clip_style, clip_test  I64 [C]
// and __metadata__: format "motiongan-dataset", version, fps, joints,
// parents, bone_lengths, styles, clip names, normalisation statistics.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "skeleton.h"
#include "status.h"

namespace mg {

struct ManifestRow {
  std::string file;      // resolved path
  std::string style;
  std::string skeleton;  // joint map name: <skeleton_dir>/<name>.tsv
  std::string source;        // the dataset it comes from: the 'source' column, else the file's folder
  std::string source_style;  // the label the source used ('source_style' column; empty: style)
  bool test = false;
  int first = 0, last = -1;  // source frames, last exclusive; -1 = end
  int line = 0;
};

struct Manifest {
  std::string dir;  // folder of the manifest; files are relative to it
  std::vector<ManifestRow> rows;
};

Status manifest_parse(const std::string& text, const std::string& dir, Manifest* out);
Status manifest_load(const std::string& path, Manifest* out);

// A skeleton folder: its canonical.tsv, and the joint map <name>.tsv read
// against it (errors name the file).
Status skeleton_dir_canonical(const std::string& dir, Skeleton* out);
Status skeleton_dir_map(const std::string& dir, const std::string& name, const Skeleton& canon, JointMap* out);

// Retargeting onto one body (motion_retarget, to the median bone lengths
// over clips): Auto does it when the manifest mixes joint maps.
enum class Retarget { Auto, On, Off };

struct DatasetOptions {
  double fps = 15;           // [1, 240]
  Retarget retarget = Retarget::Auto;
  std::string skeleton_dir;  // default: <manifest dir>/skeletons
  double max_clip_seconds = 3600;               // one clip, after its frame range
  long long max_frames = 20'000'000;            // the whole dataset at fps (about 2 GB for 25 joints)
};

struct StyleSummary {
  std::string style;
  int train_clips = 0, test_clips = 0;
  long long frames = 0;  // at the dataset's fps
  double seconds = 0;
};

// One style from one source: its clips, seconds and the labels it had there.
struct SourceSummary {
  std::string style, source;
  std::vector<std::string> labels;
  int clips = 0;
  double seconds = 0;
};

struct DatasetBuild {
  std::string bytes;  // the safetensors file
  std::vector<StyleSummary> summary;
  std::vector<SourceSummary> sources;  // by style, then source
  bool retargeted = false;
  int clips = 0;
  long long frames = 0;
};

using ProgressFn = std::function<void(int done, int total, const std::string& file)>;
Status dataset_build(const Manifest& m, const DatasetOptions& opt, DatasetBuild* out, const ProgressFn& progress = nullptr);

// A loaded dataset, as the trainer and the evaluator use it.
struct Clip {
  std::string name;
  int style = 0;
  bool test = false;
  long long start = 0;
  int frames = 0;
  std::string source, source_style;  // where it came from and its label there (empty in older files)
};

struct Dataset {
  double fps = 15;
  Skeleton skeleton;              // canonical joints with measured bone lengths
  std::vector<std::string> styles;
  std::vector<Clip> clips;
  std::vector<float> positions;   // N x J x 3
  std::vector<float> root;        // N x 3
  std::vector<float> pos_mean, pos_std;  // J*3
  int num_joints() const { return skeleton.size(); }
};

// Per style, its sources and their labels, as "bandai-namco-1 (happy), cmu142-stylelearning (happy)"
// (training clips and test clips alike; empty for a dataset file without sources).
std::vector<std::string> dataset_style_sources(const Dataset& d);

Status dataset_parse(const std::string& bytes, Dataset* out);
std::string dataset_summary_table(const std::vector<StyleSummary>& rows);
std::string dataset_source_table(const std::vector<SourceSummary>& rows);

}  // namespace mg
