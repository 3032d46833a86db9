#include <catch2/catch.hpp>
#include <cstring>
#include <nlohmann/json.hpp>

#include "model_file.h"
#include "safetensors.h"
#include "test_util.h"

namespace {
mg::Status load(const std::string& b) {
  mg::Model m;
  return mg::model_load(reinterpret_cast<const uint8_t*>(b.data()), b.size(), &m);
}
}  // namespace

TEST_CASE("model file: the tiny model loads", "[model_file]") {
  std::string b = read_src("models/tiny.safetensors");
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(b.data()), b.size(), &m).ok());
  CHECK(m.config.name == "tiny");
  CHECK(m.skeleton.size() == 21);
  CHECK(m.styles.size() == 16);
  CHECK(m.style_index("HAPPY") == m.style_index("happy"));
  CHECK(m.tensors.size() == mg::model_tensor_specs(m.config).size());
}

TEST_CASE("model file: truncations and flips never crash", "[model_file][bad]") {
  std::string b = read_src("models/tiny.safetensors");
  for (size_t n = 0; n < b.size(); n += 1 + n / 8) {
    mg::Status st = load(b.substr(0, n));
    CHECK_FALSE(st.ok());
    CHECK_FALSE(st.message().empty());
  }
  uint64_t hn;
  std::memcpy(&hn, b.data(), 8);
  for (size_t i = 0; i < 8 + hn; i += 3) {
    std::string t = b;
    t[i] = static_cast<char>(t[i] ^ 0x5a);
    mg::Status st = load(t);
    if (!st.ok()) CHECK_FALSE(st.message().empty());
  }
}

TEST_CASE("model file: wrong contents name the problem", "[model_file][bad]") {
  std::string b = read_src("models/tiny.safetensors");
  auto err = [&](const std::function<void(nlohmann::json&)>& f) { return load(edit_header(b, f)).message(); };
  CHECK_THAT(err([](nlohmann::json& h) { h["__metadata__"]["format"] = "gguf"; }), Catch::Contains("format"));
  CHECK_THAT(err([](nlohmann::json& h) { h["__metadata__"]["version"] = "9"; }), Catch::Contains("version '9'"));
  CHECK_THAT(err([](nlohmann::json& h) { h["__metadata__"].erase("styles"); }), Catch::Contains("lacks 'styles'"));
  CHECK_THAT(err([](nlohmann::json& h) { h["__metadata__"]["styles"] = "[\"a\"]"; }), Catch::Contains("styles"));
  CHECK_THAT(err([](nlohmann::json& h) { h["__metadata__"]["config"] = "{\"kernel\": 4}"; }), Catch::Contains("odd"));
  CHECK_THAT(err([](nlohmann::json& h) { h["__metadata__"]["pos_std"] = "[1,2]"; }), Catch::Contains("pos_std"));
  CHECK_THAT(err([](nlohmann::json& h) { h["out.bias"]["shape"] = {62}; }), Catch::Contains("do not hold"));
  CHECK_THAT(err([](nlohmann::json& h) {
               auto v = h["out.bias"];
               h.erase("out.bias");
               h["out.extra"] = v;
             }),
             Catch::Contains("lacks tensor 'out.bias'"));
  CHECK_THAT(err([](nlohmann::json& h) { h["out.bias"]["dtype"] = "I32"; }), Catch::Contains("F32 or F16"));
  CHECK_THAT(err([](nlohmann::json& h) {
               auto s = h["out.weight"]["shape"];
               h["out.weight"]["shape"] = {s[1], s[0], s[2], s[3]};
             }),
             Catch::Contains("has shape"));
  CHECK_THAT(load(std::string(7, 'x')).message(), Catch::Contains("8-byte"));
  CHECK_THAT(load("\xff\xff\xff\xff\xff\xff\xff\x7f{}").message(), Catch::Contains("limit"));
}

TEST_CASE("model file: non-finite weights are refused", "[model_file][bad]") {
  std::string b = read_src("models/tiny.safetensors");
  mg::StFile f;
  REQUIRE(mg::safetensors_parse(reinterpret_cast<const uint8_t*>(b.data()), b.size(), &f).ok());
  const mg::StTensor* t = f.find("enc0.conv.weight");
  REQUIRE(t);
  size_t at = (f.data - reinterpret_cast<const uint8_t*>(b.data())) + t->begin;
  float nan = NAN;
  std::memcpy(&b[at], &nan, 4);
  CHECK_THAT(load(b).message(), Catch::Contains("non-finite"));
}

TEST_CASE("model file: gait metadata is checked, and a phase model needs it", "[model_file][bad]") {
  std::string b = read_src("models/tiny.safetensors");
  const std::string speeds = nlohmann::json(std::vector<double>(16, 1.2)).dump(), cadences = nlohmann::json(std::vector<double>(16, 1.8)).dump(),
                    spreads = nlohmann::json(std::vector<double>(16, 0.05)).dump();
  auto with_gait = [&](const std::string& gait) {
    return edit_header(b, [&](nlohmann::json& h) { h["__metadata__"]["gait"] = gait; });
  };
  const std::string good = "{\"exponent\":0.3,\"speed\":" + speeds + ",\"cadence\":" + cadences + ",\"spread\":" + spreads + "}";
  std::string ok = with_gait(good);
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(ok.data()), ok.size(), &m).ok());
  REQUIRE(m.gait.size() == 16);
  CHECK(m.gait[3].cadence == Approx(1.8));
  CHECK(m.gait_exponent == Approx(0.3));
  for (const std::string& bad : {std::string("[]"), std::string("{\"exponent\":0.3}"), std::string("{\"exponent\":1e300,\"speed\":") + speeds + ",\"cadence\":" + cadences + ",\"spread\":" + spreads + "}",
                                 "{\"exponent\":0.3,\"speed\":" + nlohmann::json(std::vector<double>(16, 1e300)).dump() + ",\"cadence\":" + cadences + ",\"spread\":" + spreads + "}",
                                 "{\"exponent\":0.3,\"speed\":" + speeds + ",\"cadence\":" + nlohmann::json(std::vector<double>(16, -1)).dump() + ",\"spread\":" + spreads + "}",
                                 "{\"exponent\":0.3,\"speed\":[1,2],\"cadence\":" + cadences + ",\"spread\":" + spreads + "}", std::string("not json")}) {
    mg::Status st = load(with_gait(bad));
    INFO(bad << " -> " << st.message());
    CHECK_FALSE(st.ok());
    CHECK(st.message().find("gait") != std::string::npos);
  }
  CHECK(m.gait[3].lean_sd == 0);  // no take spreads: none
  // Take spreads: both lists or neither, in range; format and parse round-trip.
  const std::string leans = nlohmann::json(std::vector<double>(16, 2.5)).dump(), swings = nlohmann::json(std::vector<double>(16, 0.3)).dump();
  std::string spread_ok = with_gait(good.substr(0, good.size() - 1) + ",\"lean_sd\":" + leans + ",\"swing_sd\":" + swings + "}");
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(spread_ok.data()), spread_ok.size(), &m).ok());
  CHECK(m.gait[5].lean_sd == Approx(2.5));
  CHECK(m.gait[5].swing_sd == Approx(0.3));
  CHECK(m.gait[5].step_sd == 0);  // step_sd optional on its own
  std::string steps_ok = with_gait(good.substr(0, good.size() - 1) + ",\"step_sd\":" + nlohmann::json(std::vector<double>(16, 0.2)).dump() + "}");
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(steps_ok.data()), steps_ok.size(), &m).ok());
  CHECK(m.gait[2].step_sd == Approx(0.2));
  CHECK_FALSE(load(with_gait(good.substr(0, good.size() - 1) + ",\"step_sd\":" + nlohmann::json(std::vector<double>(16, 0.9)).dump() + "}")).ok());
  // How high swinging toes stay (optional): metres in [0, 0.2], kept by the round trip.
  CHECK(m.gait[2].swing_clear == 0);
  std::string clear_ok = with_gait(good.substr(0, good.size() - 1) + ",\"swing_clear\":" + nlohmann::json(std::vector<double>(16, 0.03)).dump() + "}");
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(clear_ok.data()), clear_ok.size(), &m).ok());
  CHECK(m.gait[4].swing_clear == Approx(0.03));
  // How high swings go and how low ankles go (optional): metres in [0, 0.3], kept by the round trip.
  CHECK(m.gait[4].swing_height == 0);
  const std::string height_ok = with_gait(good.substr(0, good.size() - 1) + ",\"swing_clear\":" + nlohmann::json(std::vector<double>(16, 0.03)).dump() +
                                          ",\"swing_height\":" + nlohmann::json(std::vector<double>(16, 0.045)).dump() +
                                          ",\"ankle_floor\":" + nlohmann::json(std::vector<double>(16, 0.07)).dump() +
                                          ",\"accel_top\":" + nlohmann::json(std::vector<double>(16, 45.0)).dump() +
                                          ",\"speed_top\":" + nlohmann::json(std::vector<double>(16, 1.8)).dump() +
                                          ",\"knee_exponent\":" + nlohmann::json(std::vector<double>(16, 0.25)).dump() + "}");
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(height_ok.data()), height_ok.size(), &m).ok());
  CHECK(m.gait[4].swing_height == Approx(0.045));
  CHECK(m.gait[4].ankle_floor == Approx(0.07));
  CHECK(m.gait[4].accel_top == Approx(45.0));  // how fast its takes move (optional): m/s^2 in [0, 1000]
  CHECK(m.gait[4].speed_top == Approx(1.8));      // the fastest the network saw it walk (optional): m/s in [0, 10]
  CHECK(m.gait[4].knee_exponent == Approx(0.25)); // knee range ~ speed^this past it (optional): [0, 1]
  for (const auto& [key, bads] : std::vector<std::pair<std::string, std::vector<double>>>{{"speed_top", {-0.1, 11, 1e300}}, {"knee_exponent", {-0.1, 1.5, 1e300}}})
    for (double bad : bads) {
      mg::Status st = load(with_gait(good.substr(0, good.size() - 1) + ",\"" + key + "\":" + nlohmann::json(std::vector<double>(16, bad)).dump() + "}"));
      INFO(key << " " << bad << " -> " << st.message());
      CHECK(st.message().find(key) != std::string::npos);
    }
  for (double bad : {-1.0, 1001.0, 1e300}) {
    mg::Status st = load(with_gait(good.substr(0, good.size() - 1) + ",\"accel_top\":" + nlohmann::json(std::vector<double>(16, bad)).dump() + "}"));
    INFO(bad << " -> " << st.message());
    CHECK(st.message().find("accel_top") != std::string::npos);
  }
  for (const char* key : {"swing_clear", "swing_height", "ankle_floor"})
    for (double bad : {-0.01, 0.5, 1e300}) {
      mg::Status st = load(with_gait(good.substr(0, good.size() - 1) + ",\"" + key + "\":" + nlohmann::json(std::vector<double>(16, bad)).dump() + "}"));
      INFO(key << " " << bad << " -> " << st.message());
      CHECK(st.message().find(key) != std::string::npos);
    }
  {
    std::vector<mg::GaitStyle> back;
    double e = 0;
    REQUIRE(mg::model_gait_parse(mg::model_gait_format(m.gait, m.gait_exponent), 16, &back, &e).ok());
    CHECK(back[4].swing_clear == Approx(0.03));
    CHECK(back[4].swing_height == Approx(0.045));
    CHECK(back[4].ankle_floor == Approx(0.07));
    CHECK(back[4].accel_top == Approx(45.0));
    CHECK(back[4].speed_top == Approx(1.8));
    CHECK(back[4].knee_exponent == Approx(0.25));
  }
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(spread_ok.data()), spread_ok.size(), &m).ok());
  std::vector<mg::GaitStyle> back;
  double e = 0;
  REQUIRE(mg::model_gait_parse(mg::model_gait_format(m.gait, m.gait_exponent), 16, &back, &e).ok());
  CHECK(back[5].lean_sd == Approx(2.5));
  CHECK(back[7].cadence == Approx(1.8));
  CHECK(e == Approx(0.3));
  for (const std::string& tail : {",\"lean_sd\":" + leans + "}", ",\"lean_sd\":" + leans + ",\"swing_sd\":" + nlohmann::json(std::vector<double>(16, 9)).dump() + "}",
                                  ",\"lean_sd\":" + nlohmann::json(std::vector<double>(16, -1)).dump() + ",\"swing_sd\":" + swings + "}"}) {
    mg::Status st = load(with_gait(good.substr(0, good.size() - 1) + tail));
    INFO(tail << " -> " << st.message());
    CHECK_FALSE(st.ok());
    CHECK(st.message().find("gait") != std::string::npos);
  }
  // When each foot is planted (optional): 16 lists of 2 x kStanceBins shares in [0, 1].
  const std::vector<double> shares(2 * mg::kStanceBins, 0.5);
  auto stance = [&](const nlohmann::json& st) { return with_gait(good.substr(0, good.size() - 1) + ",\"stance\":" + st.dump() + "}"); };
  std::string stance_ok = stance(std::vector<std::vector<double>>(16, shares));
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(stance_ok.data()), stance_ok.size(), &m).ok());
  REQUIRE(m.gait[4].stance.size() == 2 * mg::kStanceBins);
  CHECK(m.gait[4].stance[7] == Approx(0.5));
  REQUIRE(mg::model_gait_parse(mg::model_gait_format(m.gait, m.gait_exponent), 16, &back, &e).ok());
  CHECK(back[4].stance == m.gait[4].stance);
  std::vector<double> high = shares, low = shares, nan_share = shares;
  high[3] = 1.5, low[3] = -0.1;
  for (const nlohmann::json& bad : {nlohmann::json(std::vector<std::vector<double>>(15, shares)), nlohmann::json(std::vector<std::vector<double>>(16, high)),
                                    nlohmann::json(std::vector<std::vector<double>>(16, low)), nlohmann::json(std::vector<std::vector<double>>(16, std::vector<double>(3, 0.5))),
                                    nlohmann::json("planted")}) {
    mg::Status st = load(stance(bad));
    INFO(bad.dump().substr(0, 80) << " -> " << st.message());
    CHECK_FALSE(st.ok());
    CHECK(st.message().find("stance") != std::string::npos);
  }
  // A config with the phase input but no gait to drive it is refused (its
  // enc0 then also has the wrong shape; the gait check comes first).
  std::string phase = edit_header(b, [&](nlohmann::json& h) {
    nlohmann::json c = nlohmann::json::parse(h["__metadata__"]["config"].get<std::string>());
    c["phase"] = true;
    h["__metadata__"]["config"] = c.dump();
  });
  mg::Status st = load(phase);
  CHECK_FALSE(st.ok());
  CHECK(st.message().find("gait") != std::string::npos);
}

TEST_CASE("model file: style sources are one bounded text per style, or absent", "[model_file][bad][hostile]") {
  std::string b = read_src("models/tiny.safetensors");
  auto with = [&](const nlohmann::json& v) { return edit_header(b, [&](nlohmann::json& h) { h["__metadata__"]["style_sources"] = v.dump(); }); };
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(b.data()), b.size(), &m).ok());
  CHECK(m.style_sources.empty());
  std::vector<std::string> src(m.styles.size(), "xia (neutral)");
  src[1] = "bandai-namco-1 (happy), cmu142-stylelearning (happy)";
  std::string ok = with(src);
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(ok.data()), ok.size(), &m).ok());
  REQUIRE(m.style_sources.size() == m.styles.size());
  CHECK(m.style_sources[1] == src[1]);
  std::vector<std::string> shorter(src.begin(), src.end() - 1), huge = src;
  huge[0] = std::string(mg::kMaxStyleSourceBytes + 1, 'x');
  for (const nlohmann::json& bad : {nlohmann::json(shorter), nlohmann::json(huge), nlohmann::json::object(), nlohmann::json(std::vector<int>(src.size(), 3))}) {
    mg::Status st = load(with(bad));
    INFO(bad.dump().substr(0, 80) << " -> " << st.message());
    CHECK_FALSE(st.ok());
    CHECK(st.message().find("style_sources") != std::string::npos);
  }
}

TEST_CASE("model file: a model's style drift is a number in [0, 3], or absent", "[model_file][bad][hostile]") {
  std::string b = read_src("models/tiny.safetensors");
  auto with = [&](const std::string& v) { return edit_header(b, [&](nlohmann::json& h) { h["__metadata__"]["style_drift"] = v; }); };
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(b.data()), b.size(), &m).ok());
  CHECK(m.style_drift == -1);  // absent: the core's default
  std::string ok = with("1.25");
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(ok.data()), ok.size(), &m).ok());
  CHECK(m.style_drift == 1.25);
  for (const char* bad : {"-0.1", "3.5", "1e400", "nan", "\"1\"", "[1]", ""}) {
    mg::Status st = load(with(bad));
    INFO(bad << " -> " << st.message());
    CHECK_FALSE(st.ok());
    CHECK(st.message().find("style_drift") != std::string::npos);
  }
}

// Issue 14 (3, 4): metadata finite as double but not as float, and a frame
// rate inside the old (0, 240] that made walk_to_bvh allocate without bound.
TEST_CASE("model file: metadata beyond float range and absurd frame rates are refused", "[model_file][bad][hostile]") {
  std::string b = read_src("models/tiny.safetensors");
  auto set_first = [&](const char* key, double v) {
    return load(edit_header(b, [&](nlohmann::json& h) {
      nlohmann::json list = nlohmann::json::parse(h["__metadata__"][key].get<std::string>());
      list[0] = v;
      h["__metadata__"][key] = list.dump();
    }));
  };
  for (const char* key : {"pos_mean", "pos_std"})
    for (double v : {1e300, -1e300, 1e39}) {
      mg::Status st = set_first(key, v);
      INFO(key << " = " << v << ": " << st.message());
      CHECK_FALSE(st.ok());
      CHECK(st.message().find(key) != std::string::npos);
    }
  CHECK_FALSE(set_first("pos_std", 1e-30).ok());
  for (double fps : {1e-300, 0.5, 241.0}) {
    mg::Status st = load(edit_header(b, [&](nlohmann::json& h) {
      nlohmann::json c = nlohmann::json::parse(h["__metadata__"]["config"].get<std::string>());
      c["fps"] = fps;
      h["__metadata__"]["config"] = c.dump();
    }));
    INFO(fps << ": " << st.message());
    CHECK_THAT(st.message(), Catch::Contains("'fps' must be a number in [1, 240]"));
  }
}
