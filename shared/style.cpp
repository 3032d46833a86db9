#include "style.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "noise.h"

namespace mg {

namespace {

bool name_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; }

bool parse_number(const std::string& s, size_t* pos, double* v) {
  size_t b = *pos, e = b;
  while (e < s.size() && (std::isdigit(static_cast<unsigned char>(s[e])) || s[e] == '.' || s[e] == 'e' || s[e] == 'E' ||
                          ((s[e] == '-' || s[e] == '+') && e > b && (s[e - 1] == 'e' || s[e - 1] == 'E'))))
    ++e;
  if (e == b || e - b > 32) return false;
  char buf[40];
  std::memcpy(buf, s.data() + b, e - b);
  buf[e - b] = 0;
  char* end = nullptr;
  *v = std::strtod(buf, &end);
  if (end != buf + (e - b) || !std::isfinite(*v)) return false;
  *pos = e;
  return true;
}

}  // namespace

Status style_parse(const Model& m, const std::string& spec, std::vector<float>* weights) {
  if (spec.size() > 4096) return Status::error("the style text is longer than 4096 characters");
  std::vector<double> w(m.styles.size(), 0.0);
  size_t i = 0;
  int terms = 0;
  auto ws = [&] { while (i < spec.size() && std::isspace(static_cast<unsigned char>(spec[i]))) ++i; };
  while (true) {
    ws();
    while (i < spec.size() && spec[i] == ',') { ++i; ws(); }
    if (i >= spec.size()) break;
    double sign = 1;
    while (i < spec.size() && (spec[i] == '+' || spec[i] == '-')) {
      if (spec[i] == '-') sign = -sign;
      ++i;
      ws();
    }
    double coef = 1;
    if (i < spec.size() && (std::isdigit(static_cast<unsigned char>(spec[i])) || spec[i] == '.')) {
      if (!parse_number(spec, &i, &coef)) return errorf("style text, column %zu: expected a number", i + 1);
      ws();
      if (i < spec.size() && spec[i] == '*') { ++i; ws(); }
    }
    // Longest style name matching here (names may contain '-', as "not-confident").
    int best = -1;
    size_t best_len = 0;
    for (size_t s = 0; s < m.styles.size(); ++s) {
      const std::string& n = m.styles[s];
      if (n.size() <= best_len || i + n.size() > spec.size()) continue;
      bool eq = true;
      for (size_t k = 0; k < n.size() && eq; ++k) eq = std::tolower(static_cast<unsigned char>(spec[i + k])) == std::tolower(static_cast<unsigned char>(n[k]));
      size_t e = i + n.size();
      bool boundary = e == spec.size() || !std::isalnum(static_cast<unsigned char>(spec[e]));
      if (eq && boundary) { best = static_cast<int>(s); best_len = n.size(); }
    }
    if (best < 0) {
      size_t e = i;
      while (e < spec.size() && name_char(spec[e])) ++e;
      std::string known;
      for (const std::string& n : m.styles) known += (known.empty() ? "" : ", ") + n;
      if (i >= spec.size()) return errorf("style text, column %zu: the text ends where a style name should follow", i + 1);
      if (e == i) return errorf("style text, column %zu: expected a style name, found %s", i + 1, quote(spec.substr(i), 4).c_str());
      return errorf("unknown style %s (this model knows: %s)", quote(spec.substr(i, e - i)).c_str(), known.c_str());
    }
    i += best_len;
    ws();
    if (i < spec.size() && spec[i] == ':') {
      ++i;
      ws();
      double x;
      bool neg = false;
      if (i < spec.size() && spec[i] == '-') { neg = true; ++i; }
      if (!parse_number(spec, &i, &x)) return errorf("style text, column %zu: expected a weight after ':'", i + 1);
      coef *= neg ? -x : x;
    }
    if (std::fabs(coef) > 100) return errorf("style weight %g is outside [-100, 100]", coef);
    w[best] += sign * coef;
    if (++terms > 1024) return Status::error("the style text has more than 1024 terms");
    ws();
    if (i < spec.size() && spec[i] != ',' && spec[i] != '+' && spec[i] != '-')
      return errorf("style text, column %zu: expected ',', '+' or '-' after a style", i + 1);
  }
  if (terms == 0) return Status::error("the style text names no style");
  for (size_t k = 0; k < w.size(); ++k)  // the total too, so that the canonical text (style_format) parses again
    if (std::fabs(w[k]) > 100) return errorf("style %s adds up to weight %g, outside [-100, 100]", quote(m.styles[k]).c_str(), w[k]);
  double sum = 0;
  for (double x : w) sum += std::fabs(x);
  if (sum < 1e-6) return Status::error("the style weights cancel out to zero");
  weights->assign(w.begin(), w.end());
  return Status();
}

std::string style_format(const Model& m, const std::vector<float>& weights) {
  std::string s;
  char buf[32];
  for (size_t i = 0; i < weights.size() && i < m.styles.size(); ++i) {
    if (weights[i] == 0) continue;
    std::snprintf(buf, sizeof buf, "%.4g", weights[i]);
    s += (s.empty() ? "" : ",") + m.styles[i] + ":" + buf;
  }
  return s;
}

Status style_spec_parse(const Model& m, const std::string& text, StyleSpec* out) {
  StyleSpec r;
  if (text.find('=') == std::string::npos && text.find(';') == std::string::npos) {
    MG_TRY(style_parse(m, text, &r.coarse));
    *out = std::move(r);
    return Status();
  }
  if (text.size() > 4096) return Status::error("the style text is longer than 4096 characters");
  auto trim = [](std::string v) {
    while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back()))) v.pop_back();
    size_t b = 0;
    while (b < v.size() && std::isspace(static_cast<unsigned char>(v[b]))) ++b;
    return v.substr(b);
  };
  bool have_coarse = false, have_fine = false, have_split = false;
  r.split = std::min(kStyleSplit, m.config.levels());
  for (size_t i = 0; i <= text.size();) {
    size_t semi = text.find(';', i);
    if (semi == std::string::npos) semi = text.size();
    const std::string part = trim(text.substr(i, semi - i));
    i = semi + 1;
    if (part.empty()) continue;
    const size_t eq = part.find('=');
    if (eq == std::string::npos)
      return errorf("layer mix: %s has no '='; write coarse=<style>;fine=<style>[;split=N]", quote(part, 24).c_str());
    std::string key = trim(part.substr(0, eq));
    for (char& ch : key) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    const std::string val = part.substr(eq + 1);
    if (key == "coarse" || key == "fine") {
      bool& have = key == "coarse" ? have_coarse : have_fine;
      if (have) return errorf("layer mix: %s= is given twice", key.c_str());
      have = true;
      Status st = style_parse(m, val, key == "coarse" ? &r.coarse : &r.fine);
      if (!st) return errorf("layer mix, %s: %s", key.c_str(), st.message().c_str());
    } else if (key == "split") {
      if (have_split) return Status::error("layer mix: split= is given twice");
      have_split = true;
      const std::string v = trim(val);
      if (v.size() != 1 || v[0] < '1' || v[0] - '0' > m.config.levels())
        return errorf("layer mix: split=%s; expected a level from 1 to %d (fine layers: the levels below it)", quote(v, 8).c_str(), m.config.levels());
      r.split = v[0] - '0';
    } else {
      return errorf("layer mix: unknown key %s (coarse, fine, split)", quote(key, 16).c_str());
    }
  }
  if (!have_coarse || !have_fine) return Status::error("layer mix: give both coarse=<style> and fine=<style>");
  *out = std::move(r);
  return Status();
}

std::string style_spec_format(const Model& m, const StyleSpec& s) {
  if (!s.layered()) return style_format(m, s.coarse);
  return "coarse=" + style_format(m, s.coarse) + ";fine=" + style_format(m, s.fine) + ";split=" + std::to_string(s.split);
}

void style_noise(uint32_t seed, int n, float* z) { normal_noise(seed, n, z); }

namespace {

// style_w for noise z (null: each style's mean w).
void style_w_z(const Generator& g, const Model& m, const std::vector<float>& a, const float* z, float strength, float* w, float variation) {
  const int D = m.config.style_dim, S = static_cast<int>(m.styles.size());
  std::vector<float> wi(D), ws(D), mix(D, 0.f), bar(D, 0.f);
  for (int s = 0; s < S; ++s)
    for (int k = 0; k < D; ++k) bar[k] += m.style_mean_w[s][k] / S;
  for (int s = 0; s < S && s < static_cast<int>(a.size()); ++s) {
    if (a[s] == 0) continue;
    wi = m.style_mean_w[s];
    if (z) {
      g.style_w(s, z, ws.data());
      for (int k = 0; k < D; ++k) wi[k] += variation * (ws[k] - wi[k]);
    }
    for (int k = 0; k < D; ++k) mix[k] += a[s] * wi[k];
  }
  for (int k = 0; k < D; ++k) w[k] = bar[k] + strength * (mix[k] - bar[k]);
}

}  // namespace

void style_w(const Generator& g, const Model& m, const std::vector<float>& a, uint32_t seed, float strength, float* w, float variation) {
  std::vector<float> z(m.config.z_dim);
  if (seed) style_noise(seed, m.config.z_dim, z.data());
  style_w_z(g, m, a, seed ? z.data() : nullptr, strength, w, variation);
}

void style_track(const Generator& g, const Model& m, const std::vector<float>& a, uint32_t seed, float strength, int frames,
                 std::vector<float>* out, float drift, float variation) {
  const int D = m.config.style_dim, Z = m.config.z_dim;
  out->assign(static_cast<size_t>(std::max(frames, 0)) * D, 0.f);
  if (frames <= 0) return;
  if (seed == 0 || drift <= 0) {  // the mean take, or no drift: one w throughout
    style_w(g, m, a, seed, strength, out->data(), variation);
    for (int t = 1; t < frames; ++t) std::copy_n(out->data(), D, out->data() + static_cast<size_t>(t) * D);
    return;
  }
  // Key k (k = 0 .. n + 2) sits at frame (k - 1) step; frame t lies between keys i = floor(t / step) + 1 and i + 1.
  const double step = std::max(1.0, kStyleDriftSeconds * m.config.fps);
  const int n = static_cast<int>(std::ceil(frames / step)) + 3;
  std::vector<float> z0(Z), nk(Z), zp(Z), zm(Z), w0(D), wp(D), wm(D), keys(static_cast<size_t>(n) * D);
  style_noise(seed, Z, z0.data());
  style_w_z(g, m, a, z0.data(), strength, w0.data(), variation);
  for (int k = 0; k < n; ++k) {  // w0 + (w(z0 + drift n_k) - w(z0 - drift n_k)) / 2: about the take's own w, not drawn towards the mean
    normal_noise(seed * 0x9E3779B1u + 0x7F4A7C15u + static_cast<uint32_t>(k) * 0x85EBCA6Bu, Z, nk.data());
    for (int i = 0; i < Z; ++i) {
      zp[i] = z0[i] + drift * nk[i];
      zm[i] = z0[i] - drift * nk[i];
    }
    style_w_z(g, m, a, zp.data(), strength, wp.data(), variation);
    style_w_z(g, m, a, zm.data(), strength, wm.data(), variation);
    for (int i = 0; i < D; ++i) keys[static_cast<size_t>(k) * D + i] = w0[i] + (wp[i] - wm[i]) / 2;
  }
  for (int t = 0; t < frames; ++t) {  // uniform cubic B-spline through keys i - 1 .. i + 2
    const double u = t / step;
    const int i = static_cast<int>(u) + 1;
    const double f = u - std::floor(u), b[4] = {(1 - f) * (1 - f) * (1 - f) / 6, (3 * f * f * f - 6 * f * f + 4) / 6,
                                                (-3 * f * f * f + 3 * f * f + 3 * f + 1) / 6, f * f * f / 6};
    float* w = out->data() + static_cast<size_t>(t) * D;
    for (int k = 0; k < D; ++k) {
      double s = 0;
      for (int j = 0; j < 4; ++j) s += b[j] * keys[static_cast<size_t>(i - 1 + j) * D + k];
      w[k] = static_cast<float>(s);
    }
  }
}

double style_max_step(const std::vector<GaitStyle>& gait) {
  double longest = 0;
  for (const GaitStyle& g : gait) longest = std::max(longest, g.speed / std::max(g.cadence, 1e-3));
  return kMaxStepMargin * longest;
}

namespace {

// A per-style figure of a mix: weighted by the mix's positive weights, the
// missing weight (1 - their sum) going to the mean over styles.
template <class Of>
double gait_mix(const Model& m, const std::vector<float>& a, Of of) {
  const int S = static_cast<int>(m.gait.size());
  double bar = 0, mix = 0, sum = 0;
  for (int s = 0; s < S; ++s) {
    bar += of(m.gait[s]) / S;
    if (s < static_cast<int>(a.size()) && std::isfinite(a[s]) && a[s] > 0) mix += a[s] * of(m.gait[s]), sum += a[s];
  }
  const double rest = std::max(0.0, 1 - sum);
  return (mix + rest * bar) / std::max(sum + rest, 1e-9);
}

}  // namespace

double style_step_sd(const Model& m, const std::vector<float>& a) {
  if (m.gait.empty()) return kGaitStepSd;
  return gait_mix(m, a, [](const GaitStyle& g) { return std::clamp(g.step_sd, kGaitStepSd, kMaxGaitStepSd); });
}

bool style_gait(const Model& m, const std::vector<float>& a, uint32_t seed, float strength, GaitPlan* out) {
  GaitPlan r;
  const int S = static_cast<int>(m.gait.size());
  if (S == 0 || S != static_cast<int>(m.styles.size())) return false;
  double bar[3] = {0, 0, 0}, mix[3] = {0, 0, 0}, sum = 0;
  auto logs = [&](int s, double* l) {
    l[0] = std::log(m.gait[s].speed);
    l[1] = std::log(m.gait[s].cadence);
    l[2] = std::log(std::max(m.gait[s].spread, 1e-3));
  };
  for (int s = 0; s < S; ++s) {
    double l[3];
    logs(s, l);
    for (int k = 0; k < 3; ++k) bar[k] += l[k] / S;
    if (s < static_cast<int>(a.size()) && std::isfinite(a[s])) {
      for (int k = 0; k < 3; ++k) mix[k] += a[s] * l[k];
      sum += a[s];
    }
  }
  double g[3];
  for (int k = 0; k < 3; ++k) g[k] = bar[k] + strength * (mix[k] + (1 - sum) * bar[k] - bar[k]);
  r.gait.speed = std::clamp(std::exp(g[0]), 0.3, 2.2);
  r.gait.cadence = std::clamp(std::exp(g[1]), 0.8, 3.0);
  r.gait.spread = std::clamp(std::exp(g[2]), 0.0, 0.2);
  r.exponent = m.gait_exponent;
  r.max_step = style_max_step(m.gait);
  r.gait.swing_clear = gait_mix(m, a, [](const GaitStyle& g) { return g.swing_clear; });
  r.gait.swing_height = gait_mix(m, a, [](const GaitStyle& g) { return g.swing_height; });
  r.gait.ankle_floor = gait_mix(m, a, [](const GaitStyle& g) { return g.ankle_floor; });
  // The fastest seen: not known (0) unless every style the mix draws on
  // knows it (the styles' mean stands in for the weight a mix lacks), as a
  // 0 would pull the mix's down.
  if (gait_mix(m, a, [](const GaitStyle& g) { return g.speed_top > 0 ? 1.0 : 0.0; }) > 1 - 1e-9)
    r.gait.speed_top = gait_mix(m, a, [](const GaitStyle& g) { return g.speed_top; });
  r.gait.knee_exponent = gait_mix(m, a, [](const GaitStyle& g) { return g.knee_exponent; });
  // When each foot is planted: the mix's weighted shares (the styles' mean
  // for a mix that sums to 0 or less), each within [0, 1].
  if (std::all_of(m.gait.begin(), m.gait.end(), [](const GaitStyle& g) { return g.stance.size() == 2 * kStanceBins; })) {
    r.gait.stance.assign(2 * kStanceBins, 0.f);
    for (int s = 0; s < S; ++s) {
      const double as = s < static_cast<int>(a.size()) && std::isfinite(a[s]) ? a[s] : 0.0;
      const double k = sum > 1e-6 ? as / sum : 1.0 / S;
      for (int i = 0; i < 2 * kStanceBins; ++i) r.gait.stance[i] += static_cast<float>(k * m.gait[s].stance[i]);
    }
    for (float& x : r.gait.stance) x = std::clamp(x, 0.f, 1.f);
  }
  if (seed) {
    float n[2];
    style_noise(seed ^ 0x6A09E667u, 2, n);  // a stream apart from the seed's z
    r.phase0 = 0.5 * (1 + std::erf(n[0] / std::sqrt(2.0)));
    r.gait.cadence *= std::exp(r.gait.spread * std::clamp(static_cast<double>(n[1]), -2.0, 2.0));
    r.step_sd = style_step_sd(m, a);
    r.step_seed = seed ^ 0xBB67AE85u;
  }
  *out = r;
  return true;
}

bool style_gait(const Model& m, const StyleSpec& s, uint32_t seed, float strength, GaitPlan* out) {
  return style_gait(m, s.coarse, seed, strength, out);
}

TakeVariation style_take(const Model& m, const std::vector<float>& a, uint32_t seed) {
  TakeVariation t;
  if (!seed || m.gait.empty()) return t;
  const double lean = gait_mix(m, a, [](const GaitStyle& g) { return g.lean_sd; }),
               swing = gait_mix(m, a, [](const GaitStyle& g) { return g.swing_sd; });
  double n[2];
  even_noise(seed, n);
  t.lean = kTakeSpread * lean * std::clamp(n[0], -kTakeClamp, kTakeClamp);
  t.swing_gain = std::clamp(std::exp(kSwingSpread * swing * std::clamp(n[1], -kTakeClamp, kTakeClamp)), kMinSwingGain, kMaxSwingGain);
  for (const GaitStyle& g : m.gait) t.hands_accel = std::max(t.hands_accel, g.accel_top);
  return t;
}

void style_walk(const Generator& g, const Model& m, const StyleSpec& s, uint32_t seed, float strength, int frames, std::vector<float>* w,
                WalkOptions* wo) {
  const size_t D = static_cast<size_t>(m.config.style_dim);
  wo->take = style_take(m, s.coarse, seed);
  w->assign(D, 0.f);
  style_w(g, m, s.coarse, seed, strength, w->data());
  const float drift = m.style_drift >= 0 ? static_cast<float>(m.style_drift) : kStyleDrift;
  style_track(g, m, s.coarse, seed, strength, frames, &wo->w_track, drift);
  wo->fine_layers.clear();
  wo->fine_w.clear();
  wo->fine_track.clear();
  if (!s.layered()) return;
  for (int i = 0; i < g.adain_layers(); ++i) wo->fine_layers.push_back(g.adain_layer_level(i) < s.split);
  wo->fine_w.assign(D, 0.f);
  style_w(g, m, s.fine, seed, strength, wo->fine_w.data());
  style_track(g, m, s.fine, seed, strength, frames, &wo->fine_track, drift);
}

// ---- URL state ------------------------------------------------------------

namespace {

const char* kB64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";

std::string b64url(const std::string& in) {
  std::string o;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = (uint8_t)in[i] << 16 | (uint8_t)in[i + 1] << 8 | (uint8_t)in[i + 2];
    for (int k = 18; k >= 0; k -= 6) o += kB64[(v >> k) & 63];
  }
  if (i + 1 == in.size()) {
    uint32_t v = (uint8_t)in[i] << 16;
    o += kB64[(v >> 18) & 63];
    o += kB64[(v >> 12) & 63];
  } else if (i + 2 == in.size()) {
    uint32_t v = (uint8_t)in[i] << 16 | (uint8_t)in[i + 1] << 8;
    for (int k = 18; k >= 6; k -= 6) o += kB64[(v >> k) & 63];
  }
  return o;
}

Status unb64url(const std::string& in, std::string* out) {
  if (in.size() % 4 == 1) return Status::error("the path code has a bad length (not base64url)");
  out->clear();
  uint32_t acc = 0;
  int bits = 0;
  for (char c : in) {
    const char* p = c ? std::strchr(kB64, c) : nullptr;
    if (!p) return errorf("the path code holds '%c', which is not base64url", std::isprint(static_cast<unsigned char>(c)) ? c : '?');
    acc = acc << 6 | static_cast<uint32_t>(p - kB64);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      *out += static_cast<char>((acc >> bits) & 0xff);
    }
  }
  return Status();
}

void put_varint(std::string& s, int64_t v) {
  uint64_t z = (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63);
  do {
    uint8_t b = z & 0x7f;
    z >>= 7;
    s += static_cast<char>(b | (z ? 0x80 : 0));
  } while (z);
}

bool get_varint(const std::string& s, size_t* i, int64_t* v) {
  uint64_t z = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (*i >= s.size()) return false;
    uint8_t b = static_cast<uint8_t>(s[(*i)++]);
    z |= static_cast<uint64_t>(b & 0x7f) << shift;
    if (!(b & 0x80)) {
      *v = static_cast<int64_t>(z >> 1) ^ -static_cast<int64_t>(z & 1);
      return true;
    }
  }
  return false;
}

std::string url_unescape(const std::string& s, bool* ok) {
  std::string o;
  *ok = true;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%') {
      if (i + 2 >= s.size() || !std::isxdigit(static_cast<unsigned char>(s[i + 1])) || !std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
        *ok = false;
        return o;
      }
      o += static_cast<char>(std::strtol(s.substr(i + 1, 2).c_str(), nullptr, 16));
      i += 2;
    } else {
      o += s[i] == '+' ? ' ' : s[i];
    }
  }
  return o;
}

std::string url_escape(const std::string& s) {
  std::string o;
  char buf[4];
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == ':' || c == ',' || c == '*' || c == '=' || c == ';') o += static_cast<char>(c);
    else {
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      o += buf;
    }
  }
  return o;
}

}  // namespace

std::string url_state_encode(const UrlState& s) {
  std::string raw;
  int64_t px = 0, pz = 0;
  for (size_t i = 0; i + 1 < s.path_xz.size(); i += 2) {
    int64_t x = std::llround(s.path_xz[i] * 100), z = std::llround(s.path_xz[i + 1] * 100);
    put_varint(raw, x - px);
    put_varint(raw, z - pz);
    px = x;
    pz = z;
  }
  char num[64];
  std::string o = "v=" + std::to_string(kUrlStateVersion) + "&m=" + url_escape(s.model) + "&p=" + b64url(raw) + "&s=" + url_escape(s.style);
  if (s.speed > 0) {  // absent: the mix's natural speed
    std::snprintf(num, sizeof num, "&sp=%.3g", s.speed);
    o += num;
  }
  std::snprintf(num, sizeof num, "&seed=%u&k=%.3g", s.seed, s.strength);
  return o + num;
}

Status url_state_decode(const std::string& text_in, UrlState* out) {
  if (text_in.size() > 65536) return errorf("the link's state is %zu characters; at most 65536 are accepted", text_in.size());
  std::string text = text_in;
  if (!text.empty() && (text[0] == '#' || text[0] == '?')) text.erase(0, 1);
  UrlState s;
  bool have_v = false;
  size_t i = 0;
  while (i <= text.size()) {
    size_t amp = text.find('&', i);
    std::string kv = text.substr(i, amp == std::string::npos ? std::string::npos : amp - i);
    i = amp == std::string::npos ? text.size() + 1 : amp + 1;
    if (kv.empty()) continue;
    size_t eq = kv.find('=');
    if (eq == std::string::npos) return errorf("the link's state has '%s' without '='", kv.substr(0, 32).c_str());
    std::string key = kv.substr(0, eq);
    bool ok;
    std::string val = url_unescape(kv.substr(eq + 1), &ok);
    if (!ok) return errorf("the link's '%s' value has a bad %%-escape", key.substr(0, 16).c_str());
    auto number = [&](double lo, double hi, double* v) -> Status {
      char* end = nullptr;
      double x = std::strtod(val.c_str(), &end);
      if (val.empty() || *end || !std::isfinite(x) || x < lo || x > hi)
        return errorf("the link's '%s' is '%s'; expected a number in [%g, %g]", key.c_str(), val.substr(0, 32).c_str(), lo, hi);
      *v = x;
      return Status();
    };
    if (key == "v") {
      double v = 0;
      MG_TRY(number(1, 1000, &v));
      if (static_cast<int>(v) != kUrlStateVersion || v != std::floor(v)) return errorf("the link is state version %g; this page reads version %d", v, kUrlStateVersion);
      have_v = true;
    } else if (key == "m") {
      if (val.size() > 64) return Status::error("the link's model name is longer than 64 characters");
      for (char c : val)
        if (!name_char(c) && c != '.') return Status::error("the link's model name has characters other than letters, digits, '-', '_' and '.'");
      s.model = val;
    } else if (key == "p") {
      if (val.size() > 40000) return Status::error("the link's path is too long");
      std::string raw;
      MG_TRY(unb64url(val, &raw));
      size_t k = 0;
      int64_t x = 0, z = 0;
      s.path_xz.clear();
      while (k < raw.size()) {
        int64_t dx, dz;
        if (!get_varint(raw, &k, &dx) || !get_varint(raw, &k, &dz)) return Status::error("the link's path code is cut short");
        if (std::llabs(dx) > 10000000 || std::llabs(dz) > 10000000) return Status::error("the link's path jumps more than 100 km");
        x += dx;
        z += dz;
        if (std::llabs(x) > 10000000 || std::llabs(z) > 10000000) return Status::error("the link's path goes more than 100 km from the origin");
        s.path_xz.push_back(x / 100.0);
        s.path_xz.push_back(z / 100.0);
        if (s.path_xz.size() > 2 * 10000) return Status::error("the link's path has more than 10000 points");
      }
    } else if (key == "s") {
      if (val.empty() || val.size() > 1024) return Status::error("the link's style is empty or longer than 1024 characters");
      for (char c : val)
        if (!std::isprint(static_cast<unsigned char>(c))) return Status::error("the link's style has unprintable characters");
      s.style = val;
    } else if (key == "sp") {
      MG_TRY(number(0.2, 5, &s.speed));
    } else if (key == "seed") {
      double v = 0;
      MG_TRY(number(0, 4294967295.0, &v));
      if (v != std::floor(v)) return Status::error("the link's seed must be a whole number");
      s.seed = static_cast<uint32_t>(v);
    } else if (key == "k") {
      MG_TRY(number(-3, 3, &s.strength));
    } else if (s.ignored.size() < kUrlMaxIgnored) {  // ignored, and said: newer pages may add keys
      std::string shown = key.substr(0, 24);
      for (char& c : shown)
        if (!name_char(c) && c != '.') c = '?';
      s.ignored.push_back(shown);
    }
  }
  if (!have_v) return Status::error("the link's state has no version ('v=')");
  *out = std::move(s);
  return Status();
}

}  // namespace mg
