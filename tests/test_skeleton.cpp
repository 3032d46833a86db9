#include <catch2/catch.hpp>
#include <dirent.h>

#include <algorithm>
#include <cmath>

#include "bvh.h"
#include "skeleton.h"
#include "test_util.h"

namespace {

mg::Skeleton canonical() {
  mg::Skeleton s;
  REQUIRE(mg::skeleton_parse(read_src("data/skeletons/canonical.tsv"), &s).ok());
  return s;
}

mg::JointMap joint_map(const mg::Skeleton& canon, const std::string& name) {
  mg::JointMap m;
  mg::Status st = mg::jointmap_parse(read_src("data/skeletons/" + name + ".tsv"), canon, &m);
  INFO(st.message());
  REQUIRE(st.ok());
  return m;
}

std::vector<std::string> list_bvh(const std::string& rel) {
  std::vector<std::string> out;
  DIR* d = opendir(src_path(rel).c_str());
  REQUIRE(d != nullptr);
  while (dirent* e = readdir(d)) {
    std::string n = e->d_name;
    if (n.size() > 4 && n.substr(n.size() - 4) == ".bvh") out.push_back(rel + "/" + n);
  }
  closedir(d);
  std::sort(out.begin(), out.end());
  return out;
}

// Max over bones of (max - min) of the bone's length across frames, metres.
double bone_length_spread(const mg::Motion& m, const mg::Skeleton& canon) {
  double worst = 0;
  for (int j = 1; j < canon.size(); ++j) {
    double lo = 1e9, hi = -1e9;
    for (int f = 0; f < m.num_frames; ++f) {
      double l = mg::norm(m.at(f, j) - m.at(f, canon.parents[j]));
      lo = std::min(lo, l);
      hi = std::max(hi, l);
    }
    worst = std::max(worst, hi - lo);
  }
  return worst;
}

}  // namespace

TEST_CASE("skeleton: canonical joint list", "[skeleton]") {
  mg::Skeleton s = canonical();
  CHECK(s.size() == 21);
  CHECK(s.names[0] == "Hips");
  CHECK(s.parents[0] == -1);
  for (int j = 1; j < s.size(); ++j) CHECK(s.parents[j] < j);
}

TEST_CASE("skeleton: every sample retargets to metres with a human hip height", "[skeleton]") {
  mg::Skeleton canon = canonical();
  struct Case {
    const char* file;
    const char* map;
  } cases[] = {{"bandai_walk_happy.bvh", "bandai"},       {"bandai_cycle_normal.bvh", "bandai"},
               {"cmu_mb_07_01.bvh", "cmu_motionbuilder"}, {"cmu_3dsmax_131_01.bvh", "cmu_3dsmax"},
               {"cmu142_02.bvh", "cmu_motionbuilder"},   {"xia_angry_01.bvh", "cmu_motionbuilder"},
               {"style100_neutral_fw.bvh", "style100"}};
  for (const Case& c : cases) {
    INFO(c.file);
    mg::Bvh b;
    REQUIRE(mg::bvh_parse(read_src(std::string("tests/data/") + c.file), &b).ok());
    mg::Motion m;
    mg::Status st = mg::motion_from_bvh(b, canon, joint_map(canon, c.map), &m);
    INFO(st.message());
    REQUIRE(st.ok());
    CHECK(m.num_frames == 24);
    double hip = m.at(m.num_frames - 1, 0).y;
    CHECK(hip > 0.6);
    CHECK(hip < 1.3);
    // FK of the source skeleton keeps every source bone rigid.
    std::vector<mg::Vec3> world;
    mg::bvh_forward_kinematics(b, &world);
    double worst = 0;
    const size_t nj = b.joints.size();
    for (size_t j = 0; j < nj; ++j) {
      int p = b.joints[j].parent;
      // A joint whose position channels really move it (Bandai's Hips) is not a rigid bone;
      // Bandai's other joints repeat their offsets in position channels and are checked.
      bool translates = false;
      for (int f = 0; f < b.num_frames; ++f)
        translates |= mg::norm(mg::bvh_joint_translation(b, f, static_cast<int>(j)) - b.joints[j].offset) > 1e-3;
      if (p < 0 || translates) continue;
      double l0 = mg::norm(world[j] - world[p]);
      for (int f = 1; f < b.num_frames; ++f) worst = std::max(worst, std::fabs(mg::norm(world[f * nj + j] - world[f * nj + p]) - l0));
    }
    CHECK(worst * joint_map(canon, c.map).scale <= 1e-4);
    // Canonical bones that skip a source joint (CMU's Neck1) may flex a little.
    CHECK(bone_length_spread(m, canon) < 2e-3);
    // Legs: thigh + shin between 0.6 and 1.1 m in every set.
    std::vector<double> bl = mg::motion_bone_lengths(m, canon);
    double leg = bl[canon.find("LeftLeg")] + bl[canon.find("LeftFoot")];
    CHECK(leg > 0.6);
    CHECK(leg < 1.1);
  }
}

TEST_CASE("skeleton: a set without toes says so", "[skeleton][bad]") {
  mg::Skeleton canon = canonical();
  mg::Bvh b;
  REQUIRE(mg::bvh_parse(read_src("tests/data/aalto_k_walk_sad.bvh"), &b).ok());
  mg::Motion m;
  mg::Status st = mg::motion_from_bvh(b, canon, joint_map(canon, "aalto"), &m);
  REQUIRE_FALSE(st.ok());
  CHECK_THAT(st.message(), Catch::Contains("LeftToe"));
}

TEST_CASE("skeleton: bad joint maps are refused with a reason", "[skeleton][bad]") {
  mg::Skeleton canon = canonical();
  mg::JointMap m;
  CHECK_THAT(mg::jointmap_parse("Hips\tHips\n", canon, &m).message(), Catch::Contains("scale"));
  CHECK_THAT(mg::jointmap_parse("scale\t0.01\nHips\tHips\n", canon, &m).message(), Catch::Contains("not listed"));
  CHECK_THAT(mg::jointmap_parse("scale\t0.01\nPelvis\tHips\n", canon, &m).message(), Catch::Contains("not a canonical joint"));
  CHECK_THAT(mg::jointmap_parse("scale\t-1\n", canon, &m).message(), Catch::Contains("positive"));
  mg::Skeleton s;
  CHECK_THAT(mg::skeleton_parse("A\t-\t0 0 0\nB\tC\t0 1 0\n", &s).message(), Catch::Contains("not defined above"));
}

TEST_CASE("skeleton: the in-place Bandai cycle keeps its root motion", "[skeleton]") {
  mg::Skeleton canon = canonical();
  mg::Bvh b;
  REQUIRE(mg::bvh_parse(read_src("tests/data/bandai_cycle_normal.bvh"), &b).ok());
  mg::Motion m;
  REQUIRE(mg::motion_from_bvh(b, canon, joint_map(canon, "bandai"), &m).ok());
  mg::Vec3 d = m.at(m.num_frames - 1, 0) - m.at(0, 0);
  CHECK(std::hypot(d.x, d.z) > 0.5);  // walks forward although Hips alone stays near z = 0
}

TEST_CASE("skeleton: resampling keeps duration and endpoints", "[skeleton]") {
  mg::Motion m;
  m.num_frames = 31;
  m.num_joints = 1;
  m.fps = 30;
  for (int f = 0; f < 31; ++f) m.positions.push_back({f * 0.1, 0, 0});
  mg::Motion r = mg::motion_resample(m, 30, 15);
  CHECK(r.num_frames == 16);
  CHECK(r.at(15, 0).x == Approx(3.0));
  mg::Motion fast = mg::motion_resample(m, 45, 15);  // 1.5x speed-up augmentation
  CHECK(fast.num_frames == 11);
  CHECK(fast.at(10, 0).x == Approx(3.0));
}

// The project's training data: every BVH under data/ parses, its frame count
// matches the header, FK bone lengths are constant, the hips are at human height.
TEST_CASE("skeleton: every BVH under data/ is sound", "[skeleton][data]") {
  mg::Skeleton canon = canonical();
  int files = 0;
  // The CMU skeleton has joints between some canonical ones (Neck1 in the
  // neck, Spine1 to the shoulders): those canonical bones bend a few mm.
  struct Set {
    const char *dir, *map;
    double spread;
  };
  for (const Set& set : {Set{"data/bandai-namco-1", "bandai", 1e-4}, Set{"data/bandai-namco-2", "bandai", 1e-4},
                         Set{"data/cmu137-louislar", "cmu_motionbuilder", 5e-3}, Set{"data/cmu142-stylelearning", "cmu_motionbuilder", 5e-3}}) {
    mg::JointMap map = joint_map(canon, set.map);
    for (const std::string& rel : list_bvh(set.dir)) {
      INFO(rel);
      std::string text = read_src(rel);
      mg::Bvh b;
      mg::Status st = mg::bvh_parse(text, &b);
      INFO(st.message());
      REQUIRE(st.ok());
      size_t at = text.find("Frames:");
      REQUIRE(at != std::string::npos);
      CHECK(b.num_frames == std::atoi(text.c_str() + at + 7));
      CHECK(b.motion.size() == static_cast<size_t>(b.num_frames) * b.num_channels);
      mg::Motion m;
      REQUIRE(mg::motion_from_bvh(b, canon, map, &m).ok());
      CHECK(bone_length_spread(m, canon) <= set.spread);
      std::vector<double> hips;
      for (int f = 0; f < m.num_frames; ++f) hips.push_back(m.at(f, 0).y);
      std::sort(hips.begin(), hips.end());
      double median = hips[hips.size() / 2];
      CHECK(median > 0.6);
      CHECK(median < 1.2);
      ++files;
    }
  }
  CHECK(files == 114 + 1 + 5);
}

TEST_CASE("skeleton: retargeting puts both feet's planted toes on the floor", "[skeleton]") {
  // CMU 142's right toe joint sits 3-4 cm above its left one when planted.
  mg::Skeleton canon = canonical();
  mg::Bvh b;
  REQUIRE(mg::bvh_parse(read_src("data/cmu142-stylelearning/142_03.bvh"), &b).ok());
  mg::Motion m;
  REQUIRE(mg::motion_from_bvh(b, canon, joint_map(canon, "cmu_motionbuilder"), &m, 1).ok());
  m = mg::motion_resample(m, m.fps, 15);
  auto planted = [&](const mg::Motion& mo, const char* toe_name) {  // median height while the toe is still
    const int toe = canon.find(toe_name);
    std::vector<double> h;
    for (int f = 1; f + 1 < mo.num_frames; ++f) {
      const mg::Vec3 v = (mo.at(f + 1, toe) - mo.at(f - 1, toe)) * (mo.fps / 2);
      if (std::hypot(v.x, v.z) < 0.15) h.push_back(mo.at(f, toe).y);
    }
    std::sort(h.begin(), h.end());
    return h[h.size() / 2];
  };
  const double gap_before = planted(m, "RightToe") - planted(m, "LeftToe");
  CHECK(gap_before > 0.02);  // the case is real
  mg::Motion r = m;
  mg::motion_retarget(canon, mg::motion_bone_lengths(m, canon), &r);
  CAPTURE(gap_before, planted(r, "LeftToe"), planted(r, "RightToe"));
  CHECK(std::fabs(planted(r, "RightToe") - planted(r, "LeftToe")) < 0.005);
  for (const char* t : {"LeftToe", "RightToe"}) {
    CHECK(planted(r, t) > -0.005);
    CHECK(planted(r, t) < 0.01);
  }
  const std::vector<double> own = mg::motion_bone_lengths(m, canon), got = mg::motion_bone_lengths(r, canon);
  for (int j = 0; j < canon.size(); ++j) CHECK(got[j] == Approx(own[j]).margin(1e-9));
}

TEST_CASE("skeleton: retargeting puts every bone at its target length and scales the stride with the legs", "[skeleton]") {
  mg::Skeleton canon = canonical();
  mg::JointMap map = joint_map(canon, "cmu_motionbuilder");
  mg::Bvh b;
  REQUIRE(mg::bvh_parse(read_src("data/cmu137-louislar/137_04.bvh"), &b).ok());
  mg::Motion m;
  REQUIRE(mg::motion_from_bvh(b, canon, map, &m, 1).ok());
  const std::vector<double> own = mg::motion_bone_lengths(m, canon);
  std::vector<double> target(own.size());
  for (size_t j = 0; j < own.size(); ++j) target[j] = own[j] * (j % 2 ? 1.2 : 0.9);  // another body, unevenly
  const int ll = canon.find("LeftLeg"), lf = canon.find("LeftFoot"), rl = canon.find("RightLeg"), rf = canon.find("RightFoot");
  const double want_k = (target[ll] + target[lf] + target[rl] + target[rf]) / (own[ll] + own[lf] + own[rl] + own[rf]);
  mg::Motion r = m;
  const double k = mg::motion_retarget(canon, target, &r);
  CHECK(k == Approx(want_k));
  CHECK(std::fabs(k - 1) > 0.02);  // the case is not trivial
  const std::vector<double> got = mg::motion_bone_lengths(r, canon);
  double worst = 0, lowest = 1e9;
  for (int f = 0; f < r.num_frames; ++f)
    for (int j = 1; j < canon.size(); ++j) {
      worst = std::max(worst, std::fabs(mg::norm(r.at(f, j) - r.at(f, canon.parents[j])) - target[j]));
      lowest = std::min(lowest, r.at(f, j).y);
    }
  CHECK(worst < 1e-9);
  // The root's ground path scales by k (the floor offset only moves y).
  const int last = r.num_frames - 1;
  const double dx0 = m.at(last, 0).x - m.at(0, 0).x, dz0 = m.at(last, 0).z - m.at(0, 0).z;
  CHECK(r.at(last, 0).x - r.at(0, 0).x == Approx(dx0 * k));
  CHECK(r.at(last, 0).z - r.at(0, 0).z == Approx(dz0 * k));
  CHECK(lowest > -0.05);  // the floor back at 0 (5th percentile of the lowest joint)
  CHECK(lowest < 0.0);
  for (int j = 0; j < canon.size(); ++j) CHECK(got[j] == Approx(target[j]).margin(1e-9));
}

// CMU's LeftShoulder and RightShoulder are one point, so a network trained
// on it puts them anywhere within millimetres, crossed or not: the chest's
// side axis, taken across them alone, turned it half round (the wide
// model's marching, seed 5: an elbow at 102 m/s^2 at 30 fps for a frame).
// Taken across the arms as well, the chest keeps facing forward.
TEST_CASE("skeleton: shoulders that meet or cross do not turn the chest round", "[skeleton]") {
  mg::Skeleton s = canonical();
  const int J = s.size();
  for (int j = 1; j < J; ++j) s.bone_length[j] = 0.15;
  std::vector<mg::Vec3> pose(J);
  for (int j = 0; j < J; ++j) pose[j] = j == 0 ? mg::Vec3{0, 1, 0} : pose[s.parents[j]] + s.rest_dir[j] * 0.15;
  std::vector<mg::Vec3> rest;
  mg::skeleton_rest_offsets(s, pose.data(), &rest);
  const int chest = s.find("Chest"), ls = s.find("LeftShoulder"), rs = s.find("RightShoulder"), la = s.find("LeftArm"), ra = s.find("RightArm");
  for (double cross : {0.0, 0.002}) {  // the shoulders at the chest's point, or 2 mm crossed
    std::vector<mg::Vec3> p = pose;
    p[ls] = p[chest] + mg::Vec3{-cross / 2, 0.05, 0};
    p[rs] = p[chest] + mg::Vec3{cross / 2, 0.05, 0};
    std::vector<mg::Quat> g(J);
    mg::skeleton_solve(s, rest, p.data(), g.data());
    std::vector<mg::Vec3> out(J);
    mg::skeleton_fk(s, rest, p[0], g.data(), out.data());
    INFO("crossed by " << cross << " m: left arm x " << out[la].x << ", right arm x " << out[ra].x);
    CHECK(out[la].x > out[ra].x);  // left is +x (the rest pose faces +z)
    CHECK(out[la].x - out[ra].x > 0.8 * (pose[la].x - pose[ra].x));
  }
}
