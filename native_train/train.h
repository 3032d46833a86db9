// train.h: the MotionGAN training loop, checkpoints and resume.
//
//   mg::TrainOptions opt;  opt.config_path = "configs/default.json"; opt.data_path = ...; opt.run_dir = "runs/default";
//   mg::Status st = mg::train_run(opt);      // progress on stderr, log.csv + loss.svg in run_dir
//
// A run folder holds config.json (model + training settings), meta.json
// (skeleton, styles, fps of the dataset), checkpoint.pt (written atomically
// every few minutes, on SIGINT/SIGTERM and at the end), log.csv and loss.svg.
// `resume` restores models, optimisers, both RNGs and the iteration, so an
// interrupted run continues exactly where it stopped.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "dataset.h"
#include "gait.h"
#include "model.h"
#include "model_config.h"
#include "distributed.h"
#include "status.h"

namespace mg {

constexpr int kMaxBatch = 4096;  // windows per iteration, over all ranks


struct TrainConfig {
  int batch = 32;  // [1, kMaxBatch]
  long long iters = 12000;
  double lr_g = 2e-4, lr_d = 1e-4, beta1 = 0.5, beta2 = 0.999;
  double w_adv = 1.0, w_style = 5.0, w_curve = 0.1, w_bone = 0.1, w_d_style = 1.0;
  // Diversity (Yang et al., "Diversity-Sensitive Conditional GANs", ICLR
  // 2019; Mao et al., "Mode Seeking GANs", CVPR 2019): the G step also runs
  // half the batch with fresh z and subtracts w_div * min(mean |G(z1) -
  // G(z2)| / mean |z1 - z2|, div_cap), so different z give different walks
  // (poses in normalised units). 0: off.
  double w_div = 0, div_cap = 0.2;
  double real_target = 0.9, fake_target = 0.1;
  std::vector<double> speed_factors = {0.8, 1.0, 1.25};  // frame-rate augmentation
  // Random yaw needs no setting: poses and inputs are in the path's frame, so
  // every yaw of a clip gives the same windows (tests/test_trainer.cpp).
  // Gait (ModelConfig::phase): contact-aware foot loss, after Holden, Saito,
  // Komura 2016: the generated toe's ground speed, weighted by how close it
  // is to the floor (metres per second). 0: off.
  double w_foot = 0;
  // The foot loss weights each toe by how surely its style's real takes have
  // that foot planted at the frame's phase (train_stance_table) instead of
  // by its height, and adds a term against feet on tiptoe (train.cpp,
  // foot_loss). Needs ModelConfig::phase.
  bool foot_stance = false;
  double w_tiptoe = 1;  // with foot_stance: the weight of the tiptoe term within the foot loss
  double w_hover = 0;   // with foot_stance: the weight of the hover term (a foot raised or lowered in place)
  double smooth_sigma = 6;  // frames: turns captured root paths into drawn-like paths
  bool smooth_twice = false;  // twicing (path_smooth): turns keep their radius
  int curve_pool = 8;       // frames: the curve loss compares the root's drift, not its sway
  double checkpoint_minutes = 5;
  long long checkpoint_every = 0;  // iterations; 0 = by time only
  int log_every = 10;
  uint64_t seed = 1;
  int threads = 2;
  std::string license;
  DiscriminatorConfig disc;
};

// The whole config file: {"model": {...}, "train": {...}}.
struct RunConfig {
  ModelConfig model;
  TrainConfig train;
  std::string text;  // as read
};
Status run_config_parse(const std::string& json_text, RunConfig* out);

struct TrainOptions {
  std::string config_path, data_path, run_dir;
  long long iters = -1;  // overrides the config when >= 0
  bool resume = false;
  // Start --out from this run's checkpoint (weights, optimisers, RNGs,
  // iteration, statistics, log) with the training settings of config_path,
  // whose model section must equal the source run's: a second stage such as
  // a fine-tune with another loss.
  std::string from;
  bool quiet = false;
  int batch = -1;        // overrides the config when > 0 (the combined batch of all ranks)
  int threads = -1;      // LibTorch threads per process; overrides the config when > 0
  // Data-parallel processes (see distributed.h). Only rank 0 writes the run
  // folder; with --resume every rank reads it, so it must be shared.
  DistOptions dist;
};

Status train_run(const TrainOptions& opt);

// What export, eval and tests need from a finished or running run.
struct RunState {
  RunConfig cfg;
  GenNet g{nullptr};
  Discriminator d{nullptr};
  long long iter = 0;
  torch::Tensor pos_mean, pos_std;  // [3J]
  Skeleton skeleton;
  std::vector<std::string> styles;
  double fps = 15;
  // Each style's real walking speed and cadence (training clips at their own
  // speed), and the exponent of cadence over speed: what inference drives
  // the phase with. Empty for runs from before the gait model.
  std::vector<GaitStyle> gait;
  double gait_exponent = 0.5;
  std::vector<std::string> style_sources;  // per style: its sources and labels there (may be empty)
  torch::Tensor stance;  // [S, 2, kStanceBins] with TrainConfig::foot_stance (not saved: made from the data)
};
Status run_load(const std::string& run_dir, RunState* out);

// Median milliseconds of one training iteration (D step + G step) of a config
// on random data of the real shapes (the C++ side of scripts/bench_train_step.sh).
Status train_bench_step(const std::string& config_text, const Skeleton& skeleton, int batch, int reps, int num_styles, double* ms);

// Sets OpenBLAS to one thread (LibTorch's own threads parallelise) and
// LibTorch to `threads`.
void train_set_threads(int threads);

// Training windows built from a dataset: path-frame poses and path features.
struct TrainData {
  struct Entry {
    int style;
    int frames;
    std::vector<float> pose;  // frames x 3J, path frame, metres
    std::vector<float> feat;  // frames x 3: path features
    std::vector<float> phase; // frames x 3: gait phase features of the clip's own phase (gait.h)
    double factor = 1;        // frame-rate augmentation it was made with
    int steps = 0;            // steps found by gait_phase
    std::vector<Vec3> path;   // frames: the smoothed ground path (what a user would draw)
    std::vector<Vec3> world;  // frames x J: world positions, metres
  };
  std::vector<Entry> entries;
  std::vector<std::vector<int>> by_style;
  int num_joints = 0;
};
TrainData train_data_build(const Dataset& d, const TrainConfig& tc, int window, bool test_split);
// Each style's speed and cadence over its entries of speed factor 1, and the
// pooled within-style exponent of cadence over speed.
void train_gait_stats(const TrainData& td, int num_styles, double fps, std::vector<GaitStyle>* styles, double* exponent);
// How a style's takes differ at one speed, over td's captured takes, each
// feature about its slope in log speed fitted within styles over them
// (GaitStyle's spread: log cadence, 5 % for a style with one take; lean_sd,
// swing_sd: 0 for one take; step_sd; accel_top, the fastest take's
// acceleration p99; speed_top, the fastest take's speed times top_factor;
// knee_exponent).
void train_take_spreads(const TrainData& td, const Skeleton& skeleton, double fps, double top_factor, std::vector<GaitStyle>* gait);
// The largest of a config's frame-rate factors (1 for none): how much faster
// than its takes the network saw a style walk.
double train_top_factor(const TrainConfig& tc);
// Per style, foot and phase bin (kStanceBins per cycle), [S][2][bins]: the
// share of td's captured-rate frames that foot is planted in (its toe
// under kStanceToeHeight, slower than kToeStillSpeed). What the foot loss
// with TrainConfig::foot_stance weights each toe by, and (GaitStyle::stance,
// train_stance_set) when the core's foot cleanup may lock a toe.
constexpr double kStanceToeHeight = 0.02;
std::vector<float> train_stance_table(const TrainData& td, const Skeleton& skeleton, double fps, int num_styles);
void train_stance_set(const std::vector<float>& table, std::vector<GaitStyle>* gait);
// The foot loss (m/s) of generated poses (normalised by mean, std; [B, 3J,
// T]) under their generator inputs feat ([B, rows, T]). Without a stance
// table: the toes' ground speed, weighted by closeness to the floor (1
// below 3 cm, 0 above 5; weights detached), after Holden, Saito, Komura
// 2016; that also slows a toe lifting off or landing, which the network
// learnt as feet raised and lowered in place. With one (stance, [S, 2,
// kStanceBins], for styles style [B]): each toe's ground speed plus 5 x its
// height above 1 cm, weighted by how surely its style's real takes have
// that foot planted at the frame's phase (0 up to 80 % of their frames, 1
// at all); plus w_tiptoe x, where a toe is
// within 2 cm of the floor, how far the sine of its foot's pitch passes
// sin 72 degrees (kMaxFootPitch: a foot on tiptoe); plus w_hover x, where a
// toe is kHoverLow-kHoverHigh up (gait.h; fading over 1 cm past either
// edge, weights detached), how far its ground speed falls short of
// kHoverSpeed (a foot raised or lowered in place).
torch::Tensor foot_loss(const torch::Tensor& pose_norm, const torch::Tensor& feat, const torch::Tensor& mean, const torch::Tensor& std,
                        const Skeleton& skeleton, double fps, const torch::Tensor& style = {}, const torch::Tensor& stance = {},
                        double w_tiptoe = 1, double w_hover = 0);
// Appends the test split's entries to td (the take spreads come from every
// take: a style with two takes has one in each split).
void train_data_add_test(const Dataset& d, const TrainConfig& tc, int window, TrainData* td);
// Per-channel mean and standard deviation (floored at 1e-3) of the entries' poses.
void train_pose_stats(const TrainData& td, std::vector<float>* mean, std::vector<float>* std);
// Poses of a dataset clip range in the path frame (shared with eval).
void clip_to_path_frame(const Dataset& d, const Clip& c, double speed_factor, double sigma, TrainData::Entry* e, bool twice = false);

}  // namespace mg
