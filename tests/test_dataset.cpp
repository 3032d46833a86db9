#include <catch2/catch.hpp>
#include <cmath>

#include "dataset.h"
#include "safetensors.h"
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
  // Each clip keeps its source (the folder, without a 'source' column) and label there.
  CHECK(d.clips[4].source == "data");
  CHECK(d.clips[4].source_style == "normal");
  CHECK(mg::dataset_style_sources(d) == std::vector<std::string>{"data (angry)", "data (happy)", "data (mj)", "data (normal)"});
}

TEST_CASE("dataset: each style lists its sources and labels once, in clip order", "[dataset]") {
  mg::Dataset d;
  d.styles = {"happy", "normal", "joy"};
  CHECK(mg::dataset_style_sources(d).empty());
  d.clips = {{"a", 0, false, 0, 1, "bandai-namco-1", "happy"}, {"b", 1, false, 1, 1, "bandai-namco-2", "normal"},
             {"c", 0, true, 2, 1, "cmu142-stylelearning", "happy"}, {"d", 1, false, 3, 1, "xia", "neutral"},
             {"e", 0, false, 4, 1, "bandai-namco-1", "happy"}};
  CHECK(mg::dataset_style_sources(d) ==
        std::vector<std::string>{"bandai-namco-1 (happy), cmu142-stylelearning (happy)", "bandai-namco-2 (normal), xia (neutral)", ""});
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

namespace {
std::string built_dataset() {
  mg::Manifest m;
  REQUIRE(mg::manifest_load(src_path("tests/data/manifest.tsv"), &m).ok());
  mg::DatasetOptions opt;
  opt.skeleton_dir = src_path("data/skeletons");
  mg::DatasetBuild b;
  REQUIRE(mg::dataset_build(m, opt, &b).ok());
  return b.bytes;
}
}  // namespace

// Issue 14 (7): a clip table whose start + frames wraps, a NaN frame rate
// that passed the equality check, a parent index truncated into range.
TEST_CASE("dataset: hostile clip tables and metadata are refused", "[dataset][bad][hostile]") {
  const std::string bytes = built_dataset();
  mg::Dataset d;
  REQUIRE(mg::dataset_parse(bytes, &d).ok());
  auto meta = [&](const char* key, const std::string& value) {
    return mg::dataset_parse(edit_header(bytes, [&](nlohmann::json& h) { h["__metadata__"][key] = value; }), &d);
  };
  for (const char* fps : {"nan", "inf", "-15", "0", "1e-300", "15x", ""}) {
    mg::Status st = meta("fps", fps);
    INFO(fps << ": " << st.message());
    CHECK_THAT(st.message(), Catch::Contains("'fps'"));
  }
  for (long long bad : {4294967296LL, 4294967297LL, -4294967296LL}) {
    mg::Status st = mg::dataset_parse(edit_header(bytes, [&](nlohmann::json& h) {
      nlohmann::json p = nlohmann::json::parse(h["__metadata__"]["parents"].get<std::string>());
      p[3] = bad;
      h["__metadata__"]["parents"] = p.dump();
    }), &d);
    INFO(bad << ": " << st.message());
    CHECK_THAT(st.message(), Catch::Contains("bad parent"));
  }
  // clip_start = INT64_MAX: start + frames overflows.
  mg::StFile f;
  REQUIRE(mg::safetensors_parse(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &f).ok());
  const mg::StTensor* cs = f.find("clip_start");
  REQUIRE(cs);
  std::string bad = bytes;
  const int64_t big = INT64_MAX;
  std::memcpy(&bad[(f.data - reinterpret_cast<const uint8_t*>(bytes.data())) + cs->begin], &big, 8);
  CHECK_THAT(mg::dataset_parse(bad, &d).message(), Catch::Contains("clip 0 is out of range"));
  // A position of inf or 1e30 in the tensor data.
  const mg::StTensor* pos = f.find("root");
  for (float v : {INFINITY, 1e30f}) {
    std::string b2 = bytes;
    std::memcpy(&b2[(f.data - reinterpret_cast<const uint8_t*>(bytes.data())) + pos->begin + 4], &v, 4);
    CHECK_THAT(mg::dataset_parse(b2, &d).message(), Catch::Contains("absurd"));
  }
}

// Issue 14 (6): resampling is bounded before it allocates.
TEST_CASE("dataset: clips too long for the dataset's rate are refused before resampling", "[dataset][bad][hostile]") {
  mg::Manifest m;
  REQUIRE(mg::manifest_load(src_path("tests/data/manifest.tsv"), &m).ok());
  mg::DatasetOptions opt;
  opt.skeleton_dir = src_path("data/skeletons");
  opt.max_clip_seconds = 0.5;  // the test clips are 0.8 s
  mg::DatasetBuild b;
  CHECK_THAT(mg::dataset_build(m, opt, &b).message(), Catch::Contains("clips of at most 0.5 s"));
  opt.max_clip_seconds = 3600;
  opt.max_frames = 20;
  CHECK_THAT(mg::dataset_build(m, opt, &b).message(), Catch::Contains("split the manifest"));
  opt.max_frames = 20'000'000;
  for (double fps : {0.0, 0.5, 241.0, std::nan("")}) {
    opt.fps = fps;
    CHECK_THAT(mg::dataset_build(m, opt, &b).message(), Catch::Contains("outside [1, 240]"));
  }
}
