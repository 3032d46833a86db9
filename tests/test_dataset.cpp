#include <catch2/catch.hpp>
#include <cmath>

#include "dataset.h"
#include "test_util.h"

TEST_CASE("dataset: build from a mixed-skeleton manifest and load it back", "[dataset]") {
  mg::Manifest m;
  REQUIRE(mg::manifest_load(src_path("tests/data/manifest.tsv"), &m).ok());
  REQUIRE(m.rows.size() == 6);
  CHECK(m.rows[2].test);
  CHECK(m.rows[1].first == 2);
  mg::DatasetOptions opt;
  opt.skeleton_dir = src_path("data/skeletons");
  mg::DatasetBuild b;
  int calls = 0;
  mg::Status st = mg::dataset_build(m, opt, &b, [&](int, int, const std::string&) { ++calls; });
  INFO(st.message());
  REQUIRE(st.ok());
  CHECK(calls == 7);
  CHECK(b.clips == 6);
  mg::Dataset d;
  st = mg::dataset_parse(b.bytes, &d);
  INFO(st.message());
  REQUIRE(st.ok());
  CHECK(d.styles == std::vector<std::string>{"angry", "happy", "mj", "normal"});
  REQUIRE(d.clips.size() == 6);
  CHECK(d.clips[0].frames == 12);  // 24 frames at 30 fps -> 12 at 15 fps
  CHECK(d.clips[1].frames == 11);  // frames 2..23
  CHECK(d.clips[2].test);
  CHECK(d.num_joints() == 21);
  CHECK(d.positions.size() == d.root.size() / 3 * 21 * 3);
  // Root-relative: the Hips sit over the root at human height.
  for (const mg::Clip& c : d.clips) {
    const float* p = &d.positions[static_cast<size_t>(c.start) * 63];
    CHECK(p[0] == Approx(0).margin(1e-6));
    CHECK(p[2] == Approx(0).margin(1e-6));
    CHECK(p[1] > 0.6f);
  }
  for (float s : d.pos_std) CHECK(std::isfinite(s));
  CHECK(d.skeleton.bone_length[d.skeleton.find("LeftLeg")] > 0.3);
}

TEST_CASE("dataset: bad manifests and files name the problem", "[dataset][bad]") {
  mg::Manifest m;
  CHECK_THAT(mg::manifest_parse("file\tstyle\n", ".", &m).message(), Catch::Contains("'skeleton'"));
  CHECK_THAT(mg::manifest_parse("file\tstyle\tskeleton\n", ".", &m).message(), Catch::Contains("no clips"));
  CHECK_THAT(mg::manifest_parse("file\tstyle\tskeleton\tsplit\na.bvh\tx\tbandai\tdev\n", ".", &m).message(), Catch::Contains("split"));
  CHECK_THAT(mg::manifest_parse("file\tstyle\tskeleton\tfirst\na.bvh\tx\tbandai\t-3\n", ".", &m).message(), Catch::Contains("frame numbers"));
  REQUIRE(mg::manifest_parse("file\tstyle\tskeleton\nmissing.bvh\tx\tbandai\n", src_path("tests/data"), &m).ok());
  mg::DatasetOptions opt;
  opt.skeleton_dir = src_path("data/skeletons");
  mg::DatasetBuild b;
  CHECK_THAT(mg::dataset_build(m, opt, &b).message(), Catch::Contains("missing.bvh"));
  REQUIRE(mg::manifest_parse("file\tstyle\tskeleton\naalto_k_walk_sad.bvh\tsad\taalto\n", src_path("tests/data"), &m).ok());
  CHECK_THAT(mg::dataset_build(m, opt, &b).message(), Catch::Contains("LeftToe"));
  mg::Dataset d;
  CHECK_FALSE(mg::dataset_parse("garbage", &d).ok());
}
