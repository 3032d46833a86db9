#include "winograd.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "gemm.h"

namespace mg {

namespace {

typedef VecF vf;

// Inverse of an n x n matrix by Gauss-Jordan elimination with partial pivoting.
bool invert(std::vector<double> a, int n, std::vector<double>* inv) {
  inv->assign(static_cast<size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) (*inv)[static_cast<size_t>(i) * n + i] = 1.0;
  for (int c = 0; c < n; ++c) {
    int piv = c;
    for (int r = c + 1; r < n; ++r)
      if (std::fabs(a[static_cast<size_t>(r) * n + c]) > std::fabs(a[static_cast<size_t>(piv) * n + c])) piv = r;
    if (std::fabs(a[static_cast<size_t>(piv) * n + c]) < 1e-12) return false;
    for (int k = 0; k < n; ++k) {
      std::swap(a[static_cast<size_t>(c) * n + k], a[static_cast<size_t>(piv) * n + k]);
      std::swap((*inv)[static_cast<size_t>(c) * n + k], (*inv)[static_cast<size_t>(piv) * n + k]);
    }
    const double d = a[static_cast<size_t>(c) * n + c];
    for (int k = 0; k < n; ++k) {
      a[static_cast<size_t>(c) * n + k] /= d;
      (*inv)[static_cast<size_t>(c) * n + k] /= d;
    }
    for (int r = 0; r < n; ++r) {
      if (r == c) continue;
      const double f = a[static_cast<size_t>(r) * n + c];
      if (f == 0) continue;
      for (int k = 0; k < n; ++k) {
        a[static_cast<size_t>(r) * n + k] -= f * a[static_cast<size_t>(c) * n + k];
        (*inv)[static_cast<size_t>(r) * n + k] -= f * (*inv)[static_cast<size_t>(c) * n + k];
      }
    }
  }
  return true;
}

// Row `j` of a Vandermonde matrix with `cols` columns at point `a`; the last
// point (j == alpha - 1) is infinity: only the leading coefficient.
void vander_row(double a, bool infinity, int cols, double* row) {
  double p = 1;
  for (int k = 0; k < cols; ++k, p *= a) row[k] = infinity ? (k == cols - 1 ? 1.0 : 0.0) : p;
}

template <int A>
void input_row(const Winograd& wg, const float* x, int last, int tiles, float* phase, float* v, size_t plane) {
  const int m = wg.m, p = wg.r / 2, smax = (A - 1) / m;
  const int tv = (tiles + kVL - 1) / kVL * kVL, len = tv + smax + 1;
  // De-interleave into m phases so that every tap reads contiguous lanes:
  // x[j m + l - p] = phase[l % m][j + l / m]; zeros past the row's end.
  const int room = last + p - (m - 1);  // j < full: every phase in range
  const int full = room < 0 ? 0 : std::min(len, room / m + 1);
  for (int j = 0; j < full; ++j)
    for (int q = 0; q < m; ++q) phase[static_cast<size_t>(q) * len + j] = x[j * m + q - p];
  for (int j = full; j < len; ++j)
    for (int q = 0; q < m; ++q) {
      const int t = j * m + q - p;
      phase[static_cast<size_t>(q) * len + j] = t <= last ? x[t] : 0.f;
    }
  const float* bt = wg.bt.data();
  for (int j = 0; j < tv; j += kVL) {
    vf d[A];
    for (int l = 0; l < A; ++l) d[l] = vec_load(phase + static_cast<size_t>(l % m) * len + j + l / m);
    const int lanes = std::min(kVL, tiles - j);
    for (int xi = 0; xi < A; ++xi) {
      vf s = {};
      for (int l = 0; l < A; ++l) s += bt[xi * A + l] * d[l];
      if (lanes == kVL) {
        vec_store(v + xi * plane + j, s);
      } else {  // the row's last tiles: nothing is written past them
        float tmp[kVL];
        vec_store(tmp, s);
        std::memcpy(v + xi * plane + j, tmp, sizeof(float) * lanes);
      }
    }
  }
}

template <int A>
void output_row(const Winograd& wg, const float* u, size_t plane, int frames, float bias, float* y) {
  const int m = wg.m, tiles = (frames + m - 1) / m;
  const float* at = wg.at.data();
  for (int j = 0; j < tiles; j += kVL) {
    vf d[A];
    for (int xi = 0; xi < A; ++xi) d[xi] = vec_load(u + xi * plane + j);
    alignas(64) float out[kWinogradMaxAlpha][kVL];
    for (int i = 0; i < m; ++i) {
      vf s = bias - (vf){};
      for (int xi = 0; xi < A; ++xi) s += at[i * A + xi] * d[xi];
      vec_store(out[i], s);
    }
    const int lanes = std::min(kVL, tiles - j);
    if (lanes == kVL && (j + kVL) * m <= frames) {
      for (int k = 0; k < kVL; ++k)
        for (int i = 0; i < m; ++i) y[(j + k) * m + i] = out[i][k];
      continue;
    }
    for (int k = 0; k < lanes; ++k) {
      float* dst = y + static_cast<size_t>(j + k) * m;
      const int n = std::min(m, frames - (j + k) * m);
      for (int i = 0; i < n; ++i) dst[i] = out[i][k];
    }
  }
}

}  // namespace

Status winograd_make(int m, int r, Winograd* out) {
  const int alpha = m + r - 1;
  if (m < 1 || r < 2 || alpha < 4 || alpha > kWinogradMaxAlpha)
    return errorf("Winograd F(%d, %d) is not supported (m >= 1, r >= 2, 4 <= m + r - 1 <= %d)", m, r, kWinogradMaxAlpha);
  static const double kPoints[] = {0, 1, -1, 2, -2, 0.5, -0.5, 3, -3};
  Winograd w;
  w.m = m;
  w.r = r;
  w.alpha = alpha;
  std::vector<double> vp(static_cast<size_t>(alpha) * alpha), vh(static_cast<size_t>(alpha) * m);
  w.G.resize(static_cast<size_t>(alpha) * r);
  for (int j = 0; j < alpha; ++j) {
    const bool inf = j == alpha - 1;
    const double a = inf ? 0 : kPoints[j];
    vander_row(a, inf, alpha, &vp[static_cast<size_t>(j) * alpha]);
    vander_row(a, inf, m, &vh[static_cast<size_t>(j) * m]);
    vander_row(a, inf, r, &w.G[static_cast<size_t>(j) * r]);
  }
  std::vector<double> vpi;
  if (!invert(vp, alpha, &vpi)) return errorf("Winograd F(%d, %d): singular interpolation matrix", m, r);
  w.AT.resize(static_cast<size_t>(m) * alpha);
  w.BT.resize(static_cast<size_t>(alpha) * alpha);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < alpha; ++j) w.AT[static_cast<size_t>(i) * alpha + j] = vh[static_cast<size_t>(j) * m + i];
  for (int i = 0; i < alpha; ++i)
    for (int j = 0; j < alpha; ++j) w.BT[static_cast<size_t>(i) * alpha + j] = vpi[static_cast<size_t>(j) * alpha + i];
  w.at.assign(w.AT.begin(), w.AT.end());
  w.bt.assign(w.BT.begin(), w.BT.end());
  *out = std::move(w);
  return Status();
}

size_t winograd_phase_floats(int tiles, int m) { return static_cast<size_t>(m) * ((tiles + 15) / 16 * 16 + kWinogradMaxAlpha + 1); }

void winograd_input_row(const Winograd& wg, const float* x, int last, int tiles, float* phase, float* v, size_t plane) {
  switch (wg.alpha) {
    case 4: return input_row<4>(wg, x, last, tiles, phase, v, plane);
    case 5: return input_row<5>(wg, x, last, tiles, phase, v, plane);
    case 6: return input_row<6>(wg, x, last, tiles, phase, v, plane);
    case 7: return input_row<7>(wg, x, last, tiles, phase, v, plane);
    case 8: return input_row<8>(wg, x, last, tiles, phase, v, plane);
    case 9: return input_row<9>(wg, x, last, tiles, phase, v, plane);
    case 10: return input_row<10>(wg, x, last, tiles, phase, v, plane);
    default: break;
  }
}

void winograd_output_row(const Winograd& wg, const float* u, size_t plane, int frames, float bias, float* y) {
  switch (wg.alpha) {
    case 4: return output_row<4>(wg, u, plane, frames, bias, y);
    case 5: return output_row<5>(wg, u, plane, frames, bias, y);
    case 6: return output_row<6>(wg, u, plane, frames, bias, y);
    case 7: return output_row<7>(wg, u, plane, frames, bias, y);
    case 8: return output_row<8>(wg, u, plane, frames, bias, y);
    case 9: return output_row<9>(wg, u, plane, frames, bias, y);
    case 10: return output_row<10>(wg, u, plane, frames, bias, y);
    default: break;
  }
}

}  // namespace mg
