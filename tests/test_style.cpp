#include <catch2/catch.hpp>
#include <cmath>

#include "style.h"
#include "test_util.h"
#include "walk.h"

namespace {
// A model file of the project (its bytes kept in *keep).
mg::Model load(const std::string& path, std::string* keep) {
  *keep = read_src(path);
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(keep->data()), keep->size(), &m).ok());
  return m;
}
mg::Model tiny(std::string* keep) { return load("models/tiny.safetensors", keep); }
}  // namespace

TEST_CASE("style: names, weights and arithmetic", "[style]") {
  std::string keep;
  mg::Model m = tiny(&keep);
  std::vector<float> w;
  const int happy = m.style_index("happy"), sad = m.style_index("sad"), old = m.style_index("old"), normal = m.style_index("normal"),
            nc = m.style_index("not-confident");
  REQUIRE(mg::style_parse(m, "Happy", &w).ok());
  CHECK(w[happy] == 1);
  REQUIRE(mg::style_parse(m, "happy:0.8,sad:0.2", &w).ok());
  CHECK(w[happy] == Approx(0.8));
  CHECK(w[sad] == Approx(0.2));
  REQUIRE(mg::style_parse(m, "old - normal + not-confident", &w).ok());
  CHECK(w[old] == 1);
  CHECK(w[normal] == -1);
  CHECK(w[nc] == 1);
  REQUIRE(mg::style_parse(m, "0.5*happy + 0.5 * sad - 0.25*old", &w).ok());
  CHECK(w[old] == Approx(-0.25));
  REQUIRE(mg::style_parse(m, "happy:-0.5, sad:1.5", &w).ok());
  CHECK(w[happy] == Approx(-0.5));
  CHECK(mg::style_format(m, w) == "happy:-0.5,sad:1.5");
  // The canonical text parses again: totals stay within the term limit, tiny weights are kept.
  CHECK_THAT(mg::style_parse(m, "happy:100 + happy:100", &w).message(), Catch::Contains("'happy' adds up to weight 200"));
  REQUIRE(mg::style_parse(m, "happy:5e-7,sad:5e-7,old:5e-7", &w).ok());
  std::vector<float> back;
  REQUIRE(mg::style_parse(m, mg::style_format(m, w), &back).ok());
  CHECK(back[happy] == Approx(5e-7));
  CHECK_THAT(mg::style_parse(m, "grumpy", &w).message(), Catch::Contains("unknown style 'grumpy'"));
  CHECK_THAT(mg::style_parse(m, "happy - happy", &w).message(), Catch::Contains("cancel"));
  CHECK_THAT(mg::style_parse(m, "", &w).message(), Catch::Contains("names no style"));
  CHECK_THAT(mg::style_parse(m, "happy:1e9", &w).message(), Catch::Contains("outside"));
  CHECK_THAT(mg::style_parse(m, "happy sad", &w).message(), Catch::Contains("expected ','"));
  CHECK_THAT(mg::style_parse(m, "happy:", &w).message(), Catch::Contains("weight"));
}

TEST_CASE("style: w is linear in the mix and noise is deterministic", "[style]") {
  std::string keep;
  mg::Model m = tiny(&keep);
  mg::Generator g;
  REQUIRE(g.init(m, 64, mg::Backend::Portable).ok());
  const int D = m.config.style_dim;
  std::vector<float> a, b, ab, wa(D), wb(D), wab(D);
  REQUIRE(mg::style_parse(m, "happy", &a).ok());
  REQUIRE(mg::style_parse(m, "sad", &b).ok());
  REQUIRE(mg::style_parse(m, "happy:0.5,sad:0.5", &ab).ok());
  mg::style_w(g, m, a, 0, 1, wa.data());
  mg::style_w(g, m, b, 0, 1, wb.data());
  mg::style_w(g, m, ab, 0, 1, wab.data());
  for (int k = 0; k < D; ++k) CHECK(wab[k] == Approx(0.5f * (wa[k] + wb[k])).margin(1e-5));
  for (int k = 0; k < D; ++k) CHECK(wa[k] == Approx(m.style_mean_w[m.style_index("happy")][k]).margin(1e-6));
  float z1[8], z2[8], z3[8];
  mg::style_noise(42, 8, z1);
  mg::style_noise(42, 8, z2);
  mg::style_noise(43, 8, z3);
  for (int i = 0; i < 8; ++i) CHECK(z1[i] == z2[i]);
  CHECK(z1[0] != z3[0]);
  std::vector<float> zs(20000);
  mg::style_noise(1, 20000, zs.data());
  double mean = 0, var = 0;
  for (float z : zs) mean += z / 20000.0;
  for (float z : zs) var += (z - mean) * (z - mean) / 20000.0;
  CHECK(std::fabs(mean) < 0.03);
  CHECK(var == Approx(1.0).epsilon(0.05));
}

TEST_CASE("style: a layer mix names a coarse and a fine style and a split level", "[style][layers]") {
  std::string keep;
  mg::Model m = tiny(&keep);
  const int happy = m.style_index("happy"), sad = m.style_index("sad"), old = m.style_index("old"), L = m.config.levels();
  mg::StyleSpec s;
  REQUIRE(mg::style_spec_parse(m, "happy:0.8,sad:0.2", &s).ok());
  CHECK_FALSE(s.layered());
  CHECK(s.coarse[happy] == Approx(0.8));
  CHECK(s.split == 0);
  CHECK(mg::style_spec_format(m, s) == "happy:0.8,sad:0.2");
  REQUIRE(mg::style_spec_parse(m, " coarse = old ; FINE=happy:0.5,sad:0.5 ", &s).ok());
  REQUIRE(s.layered());
  CHECK(s.coarse[old] == 1);
  CHECK(s.fine[happy] == Approx(0.5));
  CHECK(s.fine[sad] == Approx(0.5));
  CHECK(s.split == std::min(mg::kStyleSplit, L));
  const std::string text = mg::style_spec_format(m, s);
  CHECK(text == "coarse=old:1;fine=happy:0.5,sad:0.5;split=" + std::to_string(s.split));
  mg::StyleSpec back;
  REQUIRE(mg::style_spec_parse(m, text, &back).ok());
  CHECK(back.coarse == s.coarse);
  CHECK(back.fine == s.fine);
  CHECK(back.split == s.split);
  REQUIRE(mg::style_spec_parse(m, "fine=old - sad + happy;coarse=sad;split=1", &s).ok());
  CHECK(s.split == 1);
  CHECK(s.fine[sad] == -1);
  REQUIRE(mg::style_spec_parse(m, "coarse=sad;fine=happy;split=" + std::to_string(L), &s).ok());
  CHECK(s.split == L);
  auto err = [&](const std::string& t) {
    mg::StyleSpec x;
    mg::Status st = mg::style_spec_parse(m, t, &x);
    CHECK_FALSE(st.ok());
    return st.message();
  };
  CHECK_THAT(err("coarse=old"), Catch::Contains("both coarse=<style> and fine=<style>"));
  CHECK_THAT(err("fine=old"), Catch::Contains("both"));
  CHECK_THAT(err("coarse=old;fine=grumpy"), Catch::Contains("layer mix, fine: unknown style 'grumpy'"));
  CHECK_THAT(err("coarse=old;fine=happy;split=0"), Catch::Contains("expected a level from 1 to " + std::to_string(L)));
  CHECK_THAT(err("coarse=old;fine=happy;split=" + std::to_string(L + 1)), Catch::Contains("split="));
  CHECK_THAT(err("coarse=old;fine=happy;split=1.5"), Catch::Contains("split='1.5'"));
  CHECK_THAT(err("coarse=old;coarse=sad;fine=happy"), Catch::Contains("coarse= is given twice"));
  CHECK_THAT(err("coarse=old;fine=happy;legs=sad"), Catch::Contains("unknown key 'legs'"));
  CHECK_THAT(err("coarse=old;happy"), Catch::Contains("'happy' has no '='"));
  CHECK_THAT(err("coarse=;fine=happy"), Catch::Contains("names no style"));
  CHECK_THAT(err(std::string(5000, ';')), Catch::Contains("longer than 4096"));
  // In a link the mix stays readable and comes back as typed.
  mg::UrlState u, d;
  u.path_xz = {0, 0, 1, 0};
  u.style = "coarse=old;fine=happy;split=1";
  const std::string enc = mg::url_state_encode(u);
  CHECK(enc.find("s=coarse=old;fine=happy;split=1") != std::string::npos);
  REQUIRE(mg::url_state_decode(enc, &d).ok());
  CHECK(d.style == u.style);
}

TEST_CASE("url state: round trip", "[style][url]") {
  mg::UrlState s;
  s.model = "default";
  s.path_xz = {0, 0, 1.23, -4.56, 10, 10, -3.33, 2.01};
  s.style = "happy:0.8,sad:-0.2";
  s.speed = 1.45;
  s.seed = 4000000000u;
  s.strength = 1.5;
  std::string enc = mg::url_state_encode(s);
  mg::UrlState d;
  mg::Status st = mg::url_state_decode("#" + enc, &d);
  INFO(enc << " " << st.message());
  REQUIRE(st.ok());
  CHECK(d.model == s.model);
  REQUIRE(d.path_xz.size() == s.path_xz.size());
  for (size_t i = 0; i < s.path_xz.size(); ++i) CHECK(d.path_xz[i] == Approx(s.path_xz[i]).margin(0.005));
  CHECK(d.style == s.style);
  CHECK(d.speed == Approx(1.45));
  // No speed: the link holds none, and reads back as the natural speed (0).
  mg::UrlState natural = s, back;
  natural.speed = 0;
  CHECK(mg::url_state_encode(natural).find("sp=") == std::string::npos);
  REQUIRE(mg::url_state_decode(mg::url_state_encode(natural), &back).ok());
  CHECK(back.speed == 0);
  CHECK(d.seed == s.seed);
  CHECK(d.strength == Approx(1.5));
  CHECK(mg::url_state_encode(d) == enc);
}

TEST_CASE("url state: keys it does not read are ignored and named", "[style][url]") {
  mg::UrlState d;
  REQUIRE(mg::url_state_decode("#v=1&s=sad&speed=1.8&sp=1.2", &d).ok());
  CHECK(d.style == "sad");
  CHECK(d.speed == Approx(1.2));
  CHECK(d.ignored == std::vector<std::string>{"speed"});
  std::string many = "v=1";
  for (int i = 0; i < 20; ++i) many += "&k" + std::to_string(i) + "x=1";
  REQUIRE(mg::url_state_decode(many + "&%3Cscript%3E=1", &d).ok());
  CHECK(d.ignored.size() == mg::kUrlMaxIgnored);  // the first few
  REQUIRE(mg::url_state_decode("v=1&<script>=1&" + std::string(100, 'z') + "=1", &d).ok());
  CHECK(d.ignored == std::vector<std::string>{"?script?", std::string(24, 'z')});
  CHECK(mg::url_state_encode(d).find("script") == std::string::npos);  // not written back
}

TEST_CASE("url state: hostile input is refused with a message", "[style][url][bad]") {
  mg::UrlState d;
  auto err = [&](const std::string& t) {
    mg::Status st = mg::url_state_decode(t, &d);
    REQUIRE_FALSE(st.ok());
    return st.message();
  };
  CHECK_THAT(err(""), Catch::Contains("no version"));
  CHECK_THAT(err("v=2&p="), Catch::Contains("version"));
  CHECK_THAT(err("v=1&sp=nan"), Catch::Contains("expected a number"));
  CHECK_THAT(err("v=1&sp=1e308"), Catch::Contains("expected a number"));
  CHECK_THAT(err("v=1&p=!!!!"), Catch::Contains("base64url"));
  CHECK_THAT(err("v=1&p=_____w"), Catch::Contains("cut short"));
  CHECK_THAT(err("v=1&seed=1.5"), Catch::Contains("whole number"));
  CHECK_THAT(err("v=1&seed=-1"), Catch::Contains("expected a number"));
  CHECK_THAT(err("v=1&s=%zz"), Catch::Contains("escape"));
  CHECK_THAT(err("v=1&m=<script>"), Catch::Contains("model name"));
  CHECK_THAT(err("v=1&junk"), Catch::Contains("without '='"));
  CHECK_THAT(err(std::string(70000, 'a')), Catch::Contains("at most"));
  std::string huge = "v=1&p=";
  for (int i = 0; i < 20; ++i) huge += "_____________8";
  CHECK_FALSE(mg::url_state_decode(huge, &d).ok());
}

// Issue 14 (19): a text that ends where a name should follow was reported
// with the terminating NUL ("found '"), an emoji by its lone lead byte.
TEST_CASE("style: messages for cut texts and non-ASCII names are whole", "[style][bad][hostile]") {
  std::string keep;
  mg::Model m = tiny(&keep);
  std::vector<float> w;
  for (const char* text : {"happy +", "3", "happy - 0.5", "-", "happy,"}) {
    mg::Status st = mg::style_parse(m, text, &w);
    INFO(text << ": " << st.message());
    if (std::string(text) == "happy,") {
      CHECK(st.ok());  // a trailing comma is harmless
      continue;
    }
    CHECK_THAT(st.message(), Catch::Contains("ends where a style name should follow"));
    CHECK(st.message().find('\0') == std::string::npos);
  }
  mg::Status st = mg::style_parse(m, "\xF0\x9F\x98\x80 happy", &w);  // U+1F600
  INFO(st.message());
  CHECK_THAT(st.message(), Catch::Contains("found '\xF0\x9F\x98\x80"));
  st = mg::style_parse(m, "happy + \xF0\x9F", &w);  // a cut sequence
  CHECK_THAT(st.message(), Catch::Contains("found '?\?'"));
  st = mg::style_parse(m, std::string(4000, 'x'), &w);
  CHECK(st.message().size() < 400);
}

TEST_CASE("status: quoted input is short, whole UTF-8 and printable", "[style][bad][hostile]") {
  CHECK(mg::quote("abc") == "'abc'");
  CHECK(mg::quote(std::string(100, 'a'), 10) == "'aaaaaaaaaa...'");
  CHECK(mg::quote("a\nb\x01") == "'a?b?'");
  CHECK(mg::quote("\xC3\xA9t\xC3\xA9") == "'\xC3\xA9t\xC3\xA9'");       // été kept
  CHECK(mg::quote("\xC3\xA9\xC3\xA9", 3) == "'\xC3\xA9...'");          // cut between characters, not inside one
  CHECK(mg::quote("\xFF\xC3") == "'?\?'");                               // invalid and cut bytes
  CHECK(mg::quote("\xED\xA0\x80") == "'?\?\?'");                          // a UTF-16 surrogate is not UTF-8
  const std::string big(1 << 20, 'x');
  CHECK(mg::errorf("%s", big.c_str()).message().size() <= mg::Status::kMaxMessage + 3);
}

TEST_CASE("style: a seed's take leans and swings its arms by the model's take spreads", "[style][take]") {
  std::string keep;
  mg::Model m = load("models/default.safetensors", &keep);
  const int S = static_cast<int>(m.styles.size()), old = m.style_index("old"), normal = m.style_index("normal");
  REQUIRE(old >= 0);
  REQUIRE(m.gait[old].lean_sd > 2);  // the shipped model carries its takes' spreads
  // Its cadence spread too, over every take: angry and happy have one take
  // in each split (from the train take alone: the one-take default, 5 %).
  for (const char* two_takes : {"angry", "happy"}) {
    INFO(two_takes);
    CHECK(std::fabs(m.gait[m.style_index(two_takes)].spread - 0.05) > 0.01);
  }
  std::vector<float> mix(S, 0.f);
  mix[old] = 1;
  const mg::TakeVariation mean_take = mg::style_take(m, mix, 0);
  CHECK(mean_take.lean == 0);
  CHECK(mean_take.swing_gain == 1);
  double s1 = 0, s2 = 0, l1 = 0, l2 = 0;
  const int N = 400;
  for (uint32_t seed = 1; seed <= N; ++seed) {
    const mg::TakeVariation t = mg::style_take(m, mix, seed), again = mg::style_take(m, mix, seed);
    CHECK(t.lean == again.lean);
    CHECK(t.swing_gain >= mg::kMinSwingGain);
    CHECK(t.swing_gain <= mg::kMaxSwingGain);
    CHECK(std::fabs(t.lean) <= mg::kTakeSpread * mg::kTakeClamp * m.gait[old].lean_sd + 1e-9);
    l1 += t.lean, l2 += t.lean * t.lean;
    s1 += std::log(t.swing_gain), s2 += std::log(t.swing_gain) * std::log(t.swing_gain);
  }
  const double lean_sd = std::sqrt(l2 / N - (l1 / N) * (l1 / N));
  // A standard normal clamped to +-2 has a standard deviation of 0.96.
  CHECK(lean_sd == Approx(0.96 * mg::kTakeSpread * m.gait[old].lean_sd).epsilon(0.1));
  CHECK(std::sqrt(s2 / N - (s1 / N) * (s1 / N)) > 0.3 * mg::kSwingSpread * m.gait[old].swing_sd);
  // A mix's spreads are its styles' weighted: half old, half normal leans less.
  std::vector<float> half(S, 0.f);
  half[old] = half[normal] = 0.5f;
  const double want = (m.gait[old].lean_sd + m.gait[normal].lean_sd) / 2 / m.gait[old].lean_sd;
  CHECK(mg::style_take(m, half, 7).lean == Approx(want * mg::style_take(m, mix, 7).lean).margin(1e-9));
  // A model without take spreads varies none.
  for (mg::GaitStyle& g : m.gait) g.lean_sd = g.swing_sd = 0;
  CHECK(mg::style_take(m, mix, 7).lean == 0);
  CHECK(mg::style_take(m, mix, 7).swing_gain == 1);
}

TEST_CASE("style: any few seeds in a row differ in lean and arm swing as takes do", "[style][take]") {
  // A user tries seeds 1-5: with independent draws five seeds in a row
  // could lean alike (here, over seeds 1-1000: their spread as low as 0.19
  // of the one asked for, arm swing 0.13).
  std::string keep;
  mg::Model m = load("models/default.safetensors", &keep);
  const int S = static_cast<int>(m.styles.size()), old = m.style_index("old"), normal = m.style_index("normal");
  std::vector<float> mix_old(S, 0.f), mix_normal(S, 0.f);
  mix_old[old] = 1, mix_normal[normal] = 1;
  const double lean = mg::kTakeSpread * m.gait[old].lean_sd, swing = mg::kSwingSpread * m.gait[normal].swing_sd;
  REQUIRE(std::exp(2 * swing) < mg::kMaxSwingGain);  // normal's gain is never clamped
  double lean_low = 1e9, swing_low = 1e9;
  for (int n : {5, 16})
    for (uint32_t first = 1; first <= 1000; ++first) {
      double l1 = 0, l2 = 0, s1 = 0, s2 = 0;
      for (uint32_t seed = first; seed < first + n; ++seed) {
        const double l = mg::style_take(m, mix_old, seed).lean / lean, s = std::log(mg::style_take(m, mix_normal, seed).swing_gain) / swing;
        l1 += l, l2 += l * l, s1 += s, s2 += s * s;
      }
      lean_low = std::min(lean_low, std::sqrt((l2 - l1 * l1 / n) / (n - 1)));
      swing_low = std::min(swing_low, std::sqrt((s2 - s1 * s1 / n) / (n - 1)));
    }
  CHECK(lean_low > 0.8);
  CHECK(swing_low > 0.8);
}

TEST_CASE("style: a walk's take wanders by the model's own style drift, or the core's", "[style][take]") {
  std::string keep;
  mg::Model m = tiny(&keep);
  mg::Walker walker;
  REQUIRE(walker.init(m).ok());
  std::vector<float> mix(m.styles.size(), 0.f);
  mix[0] = 1;
  const mg::StyleSpec spec{mix};
  const int frames = 60;
  auto track_of = [&](double model_drift) {
    m.style_drift = model_drift;
    std::vector<float> w;
    mg::WalkOptions wo;
    mg::style_walk(walker.generator(), m, spec, 3, 1.0f, frames, &w, &wo);
    return wo.w_track;
  };
  std::vector<float> core, own;
  mg::style_track(walker.generator(), m, mix, 3, 1.0f, frames, &core);
  mg::style_track(walker.generator(), m, mix, 3, 1.0f, frames, &own, 1.5f);
  CHECK(track_of(-1) == core);  // none in the file: kStyleDrift
  CHECK(track_of(1.5) == own);
  CHECK(own != core);
  const std::vector<float> still = track_of(0);  // no drift: one w throughout
  const size_t D = static_cast<size_t>(m.config.style_dim);
  REQUIRE(still.size() == D * frames);
  CHECK(std::equal(still.begin(), still.begin() + D, still.end() - D));
}
