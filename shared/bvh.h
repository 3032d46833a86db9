// bvh.h: parse and write Biovision Hierarchy motion files, from and to bytes.
//
//   mg::Bvh bvh;
//   mg::Status st = mg::bvh_parse(std::string_view(bytes), &bvh);
//   std::string text = mg::bvh_write(bvh);      // parse -> write -> parse is lossless
//   mg::Quat q = mg::bvh_joint_rotation(bvh, frame, joint);
//
// The parser never touches the file system, so the CLI, the browser and the
// fuzzer share it. It accepts any channel order per joint, End Sites, CRLF or
// LF, tabs or spaces. Malformed input gives a Status naming the line and what
// was expected; declared sizes are checked against the bytes present before
// anything is allocated, so "Frames: 1000000000" is an error, not an OOM.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "math3.h"
#include "status.h"

namespace mg {

enum class BvhChannel : unsigned char { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;  // index into Bvh::joints, -1 for the root
  Vec3 offset;
  std::vector<BvhChannel> channels;
  int first_channel = 0;  // column of channels[0] in a motion row
  bool has_end_site = false;
  Vec3 end_site;
};

struct Bvh {
  std::vector<BvhJoint> joints;  // depth-first file order; parents precede children
  int num_channels = 0;
  int num_frames = 0;
  double frame_time = 0;       // seconds per frame
  std::vector<double> motion;  // num_frames x num_channels, row-major, file units and degrees

  double value(int frame, int column) const {
    return motion[static_cast<size_t>(frame) * num_channels + column];
  }
  int find_joint(std::string_view name) const;  // -1 if absent
};

struct BvhLimits {
  int max_joints = 1024;
  int max_depth = 256;
  long long max_values = 200'000'000;  // frames x channels
  // Offsets and channel values beyond this are refused: 1e7 is 10 km in
  // millimetres, or 27778 turns in degrees, more than any capture holds.
  double max_abs_value = 1e7;
  double min_frame_time = 1e-4, max_frame_time = 1;  // 10 kHz to 1 Hz
};

Status bvh_parse(std::string_view text, Bvh* out, const BvhLimits& limits = BvhLimits());
// For readers that stream a file: an error unless these first bytes of it can
// start a BVH file (an optional byte-order mark, blanks, "HIERARCHY").
Status bvh_check_start(std::string_view first_bytes);

// Writes HIERARCHY and MOTION with tabs and LF. Numbers are printed with the
// fewest digits that read back to the same double (number_append_g).
std::string bvh_write(const Bvh& bvh);

// Local rotation of a joint in a frame: the product of its rotation channels
// in file order (BVH's intrinsic convention).
Quat bvh_joint_rotation(const Bvh& bvh, int frame, int joint);

// Local translation of a joint in a frame: its position channels where it has
// them (they replace the offset, as in every exporter we read), else its offset.
Vec3 bvh_joint_translation(const Bvh& bvh, int frame, int joint);

// World positions of every joint, num_frames x joints.size(), file units.
void bvh_forward_kinematics(const Bvh& bvh, std::vector<Vec3>* positions,
                            std::vector<Quat>* rotations = nullptr);

const char* bvh_channel_name(BvhChannel c);

}  // namespace mg
