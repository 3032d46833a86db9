// skeleton.h: the canonical skeleton, joint maps onto it, and retargeting of
// parsed BVH motion to canonical joint positions in metres.
//
//   mg::Skeleton canon;   mg::skeleton_parse(canonical_tsv_text, &canon);
//   mg::JointMap map;     mg::jointmap_parse(bandai_tsv_text, canon, &map);
//   mg::Motion m;         mg::motion_from_bvh(bvh, canon, map, &m);
//   // m.positions: frames x J world positions in metres, Y up, floor at y = 0
//
// The generator works on joint positions, so retargeting between skeletons
// is a choice of which source joint stands for each canonical joint plus a
// unit scale. Both live in data files (data/skeletons/*.tsv), not in code.
// Convention: right-handed, Y up, metres; the rest pose faces +Z with the
// character's left on +X.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "bvh.h"
#include "math3.h"
#include "status.h"

namespace mg {

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;        // -1 for the root (joint 0)
  std::vector<Vec3> rest_dir;      // unit direction from parent to joint in the rest pose
  std::vector<double> bone_length; // metres; 0 for the root
  int size() const { return static_cast<int>(names.size()); }
  int find(std::string_view name) const;
  // Rest offsets (bone_length * rest_dir) for BVH export.
  Vec3 rest_offset(int j) const { return rest_dir[j] * bone_length[j]; }
};

// canonical.tsv: lines "name<TAB>parent<TAB>dx dy dz" (parent "-" for the
// root, which must come first; parents precede children). '#' starts a comment.
Status skeleton_parse(std::string_view tsv, Skeleton* out);

// A joint map file: "scale<TAB>metres-per-unit", optional "floor<TAB>auto|none",
// then "canonical<TAB>source" lines ("-" for a joint the source lacks).
struct JointMap {
  double scale = 1.0;
  bool floor_auto = true;
  std::vector<std::string> source;  // per canonical joint; empty when missing
};
Status jointmap_parse(std::string_view tsv, const Skeleton& canon, JointMap* out);

// Canonical motion: the representation every other part shares.
struct Motion {
  int num_frames = 0;
  int num_joints = 0;
  double fps = 0;
  std::vector<Vec3> positions;  // num_frames x num_joints, metres
  const Vec3& at(int f, int j) const { return positions[static_cast<size_t>(f) * num_joints + j]; }
  Vec3& at(int f, int j) { return positions[static_cast<size_t>(f) * num_joints + j]; }
};

// Retargets a parsed BVH: FK over the whole source hierarchy (so root motion
// on any joint, such as Bandai's joint_Root, is kept), picks the mapped joints,
// scales to metres and, when the map asks, moves the floor to y = 0 (the 5th
// percentile of the lowest joint over the clip). Frames [first, last) only;
// last < 0 means the end.
Status motion_from_bvh(const Bvh& bvh, const Skeleton& canon, const JointMap& map, Motion* out,
                       int first_frame = 0, int last_frame = -1);

// Bone lengths measured from motion: the median over frames of each joint's
// distance to its parent (0 for the root).
std::vector<double> motion_bone_lengths(const Motion& m, const Skeleton& canon);

// Resamples motion by linear interpolation of positions (positions, unlike
// Euler angles, do not wrap), reading the frames as if captured at src_fps and
// returning frames at dst_fps. src_fps = m.fps is a plain rate change; another
// src_fps is frame-rate augmentation (src_fps = 1.5 * m.fps plays 1.5x faster).
Motion motion_resample(const Motion& m, double src_fps, double dst_fps);

// Retargets motion onto bones of the given lengths (per canonical joint,
// from its parent), so that mixed performers and skeletons share one body:
// each joint moves along its own bone direction, parents first; the root's
// translation scales by the ratio of the legs' lengths (hip to knee to
// ankle, target over the motion's own median), so a longer-legged body takes
// longer strides instead of sliding; each foot's planted toe is levelled
// onto the floor (its median height while still, taken off by pitching the
// toe about the ankle); then the floor is put back at y = 0 (the 5th
// percentile of the lowest joint). Returns that leg ratio.
double motion_retarget(const Skeleton& canon, const std::vector<double>& lengths, Motion* m);

}  // namespace mg

namespace mg {

// ---- Positions -> rotations, for BVH export ------------------------------
//
//   std::vector<Vec3> rest;  skeleton_rest_offsets(sk, mean_pose, &rest);
//   skeleton_solve(sk, rest, positions, globals, frames);  // frames x J each
//   skeleton_fk(sk, rest, root_position, globals, positions);
//   Bvh b = skeleton_to_bvh(sk, rest, roots, globals, frames, fps);
//
// The rest pose is the model's mean pose (a natural stance facing +Z), with
// the skeleton's bone lengths. A joint with one child turns by the smallest
// rotation that aligns its bone, starting from its parent's rotation, so twist
// is inherited and smooth over time; a joint with several children (Hips,
// Chest) takes its frame from the first child (up) and its Left*/Right*
// children (side). FK of the solved rotations gives a rigid skeleton.

void skeleton_rest_offsets(const Skeleton& s, const Vec3* mean_pose, std::vector<Vec3>* rest);
void skeleton_solve(const Skeleton& s, const std::vector<Vec3>& rest, const Vec3* positions, Quat* globals, int frames = 1);
void skeleton_fk(const Skeleton& s, const std::vector<Vec3>& rest, Vec3 root, const Quat* globals, Vec3* positions);
// Euler angles (degrees) of a rotation for channels Zrotation Xrotation Yrotation,
// nearest to `prev` (unwrapped) when given.
Vec3 quat_to_euler_zxy(Quat q, const Vec3* prev);
// frames x J globals and frames roots -> a BVH in centimetres, 6 channels on
// the root and 3 (Z X Y) on every other joint, End Sites on leaves.
Bvh skeleton_to_bvh(const Skeleton& s, const std::vector<Vec3>& rest, const Vec3* roots, const Quat* globals, int frames, double fps);

}  // namespace mg
