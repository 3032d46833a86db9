// winograd.h: 1-D Winograd minimal filtering F(m, r) along time, for the
// portable backend's stride-1 convs.
//
//   mg::Winograd wg;
//   mg::winograd_make(4, 5, &wg);            // F(4, 5): 8 products for 4 outputs
//   // per tile of m outputs y[i] = sum_k g[k] d[i + k] (a correlation, d has alpha values):
//   //   y = AT * ((G * g) .* (BT * d))
//
// A conv with kernel (3 rows x r frames) then becomes alpha = m + r - 1
// independent GEMMs (one per transformed tap position xi), each over the
// full input channels and kernel rows, on 1/m of the frames: alpha / (m r) of
// the direct method's multiplications (0.4 for F(4, 5), 0.6 for F(2, 5)),
// plus the two transforms, which are linear in the channels, not in their
// product. This is Lavin and Gray's "Fast Algorithms for Convolutional
// Neural Networks" (CVPR 2016) in one dimension; the matrices come from
// Toom-Cook interpolation at the points 0, 1, -1, 2, -2, 1/2, -1/2, ... and
// infinity, computed here in double precision:
//   AT = Vh^T (m x alpha), G = Vg (alpha x r), BT = Vp^-T (alpha x alpha),
// where Vg, Vh, Vp evaluate polynomials of degree r - 1, m - 1 and
// alpha - 1 at the points (by the transposition principle, the correlation
// is the transpose of the polynomial product c = Vp^-1 ((Vg g) .* (Vh h))).
#pragma once

#include <vector>

#include "status.h"

namespace mg {

constexpr int kWinogradMaxAlpha = 10;

struct Winograd {
  int m = 0, r = 0, alpha = 0;
  std::vector<double> AT;  // m x alpha
  std::vector<double> G;   // alpha x r
  std::vector<double> BT;  // alpha x alpha
  std::vector<float> at, bt;  // AT and BT in float, as the transforms use them
};

// 1 <= m, 2 <= r, 4 <= m + r - 1 <= kWinogradMaxAlpha.
Status winograd_make(int m, int r, Winograd* out);

// The input transform of one padded row, vectorised over tiles: for tile j
// in [0, tiles), v[xi * plane + j] = sum_l BT[xi][l] x[j m + l - r / 2],
// where x[t] may be read for t in [-r / 2, last] and counts as 0 beyond
// last. Nothing is written past v[xi * plane + tiles - 1]. phase is scratch
// of winograd_phase_floats(tiles, m) floats.
void winograd_input_row(const Winograd& wg, const float* x, int last, int tiles, float* phase, float* v, size_t plane);
size_t winograd_phase_floats(int tiles, int m);

// The output transform of one row: y[j m + i] = bias + sum_xi AT[i][xi]
// u[xi * plane + j] for j m + i < frames. u is read up to tiles rounded up to
// 16 in each plane.
void winograd_output_row(const Winograd& wg, const float* u, size_t plane, int frames, float bias, float* y);

}  // namespace mg
