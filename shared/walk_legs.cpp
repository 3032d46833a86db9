#include "walk_legs.h"

#include <algorithm>
#include <cmath>

namespace mg {

Vec3 unitv(Vec3 v) {
  double n = norm(v);
  return n > 1e-12 ? v * (1.0 / n) : Vec3{0, 1, 0};
}

// Moves the ankle to `target` keeping hip fixed and bone lengths; the knee
// stays in the plane of hip, target and its old position (or `pole`). A
// knee within kKneeSure of the hip-target line says little of which way it
// bends: there the foot's forward direction (toe - ankle, level; `toe`
// when given) is blended in, so a near-straight leg bent by a lift bends
// forward (clumsy's knee swung 13 cm sideways and back in one frame at a
// landing the lock raised 9 cm; the heel fix, guarded against such jumps,
// left many heels through the floor). With the toe given at every IK that
// knows it (leg_move, raise_toe, heels_above_floor, steep_toes), within 3
// cm: mg eval, default model, heels above the floor 230 -> 374 of 448
// walks, swing height 443 -> 447, hover 271 -> 270, the rest unchanged;
// wide: heels 301 -> 397 of 672, scuff 655 -> 659, spike-free 664 -> 665,
// strides 582 -> 580, swing height 622 -> 621, hover 355 -> 354, tiptoe
// 618 -> 617, float 575 -> 574 (sexy, 4 s of data), drawn-path accuracy
// 66.2 -> 66.0 %; the toe in leg_move alone: heels 246 and 331. Within 5
// cm (kept): heels 378 and 421, wide swing height 620, the rest as at 3;
// within 8: heels 376 and 433, but default swing height 445.
constexpr double kKneeSure = 0.05;
void two_bone_ik(Vec3 hip, Vec3* knee, Vec3* ankle, Vec3 target, const Vec3* pole_at, const Vec3* toe) {
  double l1 = norm(*knee - hip), l2 = norm(*ankle - *knee);
  Vec3 d = target - hip;
  double dist = std::clamp(norm(d), std::fabs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
  Vec3 u = unitv(d);
  double a = (l1 * l1 - l2 * l2 + dist * dist) / (2 * dist);
  double r = std::sqrt(std::max(l1 * l1 - a * a, 0.0));
  const Vec3 k = pole_at ? *pole_at : *knee;
  Vec3 pole = (k - hip) - u * dot(k - hip, u);
  if (toe && norm(pole) < kKneeSure) {
    Vec3 f = *toe - *ankle;
    f.y = 0;
    f = f - u * dot(f, u);
    if (norm(f) > 1e-9) pole = pole + unitv(f) * (kKneeSure - norm(pole));
  }
  if (norm(pole) < 1e-9) pole = Vec3{0, 0, 1} - u * u.z;
  pole = unitv(pole);
  *knee = hip + u * a + pole * r;
  *ankle = hip + u * dist;
}

// Moves one leg's ankle (and the toe with it) by d, keeping the hip fixed
// and the bone lengths.
void leg_move(const GaitJoints& gj, int side, Vec3* P, Vec3 d) {
  const Vec3 old_ankle = P[gj.ankle[side]];
  two_bone_ik(P[gj.hip[side]], &P[gj.knee[side]], &P[gj.ankle[side]], old_ankle + d, nullptr, &P[gj.toe[side]]);
  P[gj.toe[side]] = P[gj.toe[side]] + (P[gj.ankle[side]] - old_ankle);
}

// Raises side's ankle by up to dy (not above the toe by more than the foot's
// length) by turning the foot about its toe, the knee by two-bone IK.
void heel_up(const GaitJoints& gj, int side, Vec3* P, double dy) {
  const int ankle = gj.ankle[side], toe = gj.toe[side];
  const Vec3 t = P[toe], an = P[ankle], flat = Vec3{an.x - t.x, 0, an.z - t.z};
  const double len = norm(an - t), h = norm(flat), y = std::min(an.y + dy, t.y + len) - t.y;
  if (h < 1e-9 || !(dy > 0)) return;
  two_bone_ik(P[gj.hip[side]], &P[gj.knee[side]], &P[ankle], t + flat * (std::sqrt(std::max(0.0, len * len - y * y)) / h) + Vec3{0, y, 0}, nullptr, &t);
  P[toe] = P[ankle] + unitv(t - P[ankle]) * len;
}

namespace {
// The toe at offset o from ankle a turned about it (its heading kept) to
// height oy above the ankle, the bone's length kept (o not vertical).
Vec3 pitched_toe(Vec3 a, Vec3 o, double oy) {
  const double len = norm(o), k = std::sqrt(std::max(0.0, len * len - oy * oy)) / std::hypot(o.x, o.z);
  return a + Vec3{o.x * k, oy, o.z * k};
}
}  // namespace

namespace {
// Raises side's toe to height y (if lower) by pitching its foot about the
// ankle (toe bone length kept), or by lifting the leg where that moves the
// knee and ankle less than half as far as the pitch would move the toe. A
// straight knee (stance) moves sqrt(2 L dy) when lifted, centimetres for
// millimetres; a toe pointing down (a fast swing) moves as much when
// pitched. Returns whether it moved.
bool raise_toe(const GaitJoints& gj, int side, Vec3* P, double y) {
  const Vec3 a = P[gj.ankle[side]], o = P[gj.toe[side]] - a;
  const double len = norm(o), h = std::hypot(o.x, o.z);
  if (a.y + o.y >= y || h < 1e-12) return false;
  const Vec3 pitched = pitched_toe(a, o, std::min(y - a.y, len));
  const double dy = y - (a.y + o.y);
  Vec3 knee = P[gj.knee[side]], ankle = a;
  two_bone_ik(P[gj.hip[side]], &knee, &ankle, a + Vec3{0, dy, 0}, nullptr, &P[gj.toe[side]]);
  const double lift_move = std::max(norm(knee - P[gj.knee[side]]), norm(ankle - a));
  if (lift_move < 0.5 * norm(pitched - P[gj.toe[side]]) && ankle.y + o.y >= y - 1e-9) leg_move(gj, side, P, Vec3{0, dy, 0});
  else P[gj.toe[side]] = pitched;
  return true;
}
}  // namespace

// Lowers side's toe to height y (if higher) by turning its foot down about
// the ankle, to at most kLowerPitch degrees (toe bone length kept).
constexpr double kLowerPitch = 70;
void lower_toe(const GaitJoints& gj, int side, Vec3* P, double y) {
  const Vec3 a = P[gj.ankle[side]], o = P[gj.toe[side]] - a;
  const double len = norm(o), h = std::hypot(o.x, o.z);
  const double oy = std::max(y - a.y, -len * std::sin(kLowerPitch * kPi / 180));
  if (oy < o.y && h >= 1e-12) P[gj.toe[side]] = pitched_toe(a, o, oy);
}

// Toes never below the floor after resampling: the rigid solve gives each
// bone back the length a spline through fast-turning bones cut, and so
// lowers the toes (millimetres in stance, up to 2-3 cm in a fast swing).
// Each toe below the floor is raised onto it (raise_toe: lifting always
// gave 25 knees past 100 m/s^2 in the 448 walks of mg eval, pitching always
// 4 walks with a toe past 100 m/s^2; lifting whenever it moves less: 2
// others, and 3 more in the wide model's 672). Returns whether it moved any.
bool feet_above_floor(const GaitJoints& gj, Vec3* positions, int frames, int J) {
  bool moved = false;
  for (int f = 0; f < frames; ++f)
    for (int side = 0; side < 2; ++side) moved |= raise_toe(gj, side, positions + static_cast<size_t>(f) * J, 0.0);
  return moved;
}

// The largest acceleration (m/s^2) of `joints` inside frames a..b.
double peak_accel(const Vec3* positions, int J, double fps, int a, int b, std::initializer_list<int> joints) {
  auto P = [&](int f, int j) { return positions[static_cast<size_t>(f) * J + j]; };
  double peak = 0;
  for (int f = a + 1; f < b; ++f)
    for (int j : joints) peak = std::max(peak, norm(P(f + 1, j) - P(f, j) * 2 + P(f - 1, j)) * fps * fps);
  return peak;
}

// The velocity (m/s) of joint j at frame f of T: the central difference
// (one-sided at the ends).
Vec3 joint_velocity(const Vec3* positions, int J, int j, int T, int f, double fps) {
  const int a = std::max(f - 1, 0), b = std::min(f + 1, T - 1);
  return (positions[static_cast<size_t>(b) * J + j] - positions[static_cast<size_t>(a) * J + j]) * (fps / std::max(b - a, 1));
}

// v (one value per frame at fps) averaged over a triangle of +-r frames, r
// = fps / 15 (one generated frame).
std::vector<double> triangle_smooth(const std::vector<double>& v, double fps) {
  const int T = static_cast<int>(v.size()), r = std::max(1, static_cast<int>(std::lround(fps / 15)));
  std::vector<double> out(T, 0.0);
  for (int f = 0; f < T; ++f) {
    double sum = 0, wsum = 0;
    for (int k = std::max(f - r, 0); k <= std::min(f + r, T - 1); ++k) sum += (r + 1 - std::abs(k - f)) * v[k], wsum += r + 1 - std::abs(k - f);
    out[f] = sum / wsum;
  }
  return out;
}

namespace {
// need dilated over +-r frames (max), then triangle-averaged over as many:
// never below need, and smooth.
std::vector<double> dilate_smooth(const std::vector<double>& need, double fps) {
  const int T = static_cast<int>(need.size()), r = std::max(1, static_cast<int>(std::lround(fps / 15)));
  std::vector<double> wide(T, 0.0);
  for (int f = 0; f < T; ++f)
    for (int k = std::max(f - r, 0); k <= std::min(f + r, T - 1); ++k) wide[f] = std::max(wide[f], need[k]);
  return triangle_smooth(wide, fps);
}
}  // namespace

// Swings as high as the style's: the network's swings stayed lower than its
// style's real ones (of the toe frames faster than kSwingFast, under 3 cm:
// active 19 %, real 3; feminine 26, real 7; youthful 25, real 8; default
// model, drawn walks at natural speed), a foot skimming the floor. The
// raise of a foot is its style's real swing height (GaitStyle::swing_height)
// less its own (GaitMeasures::swing_height over its frames outside
// contacts), within 0 .. the larger of kMaxSwingRaise and kMaxSwingRaiseShare
// x its target; 0 with fewer than kMinSwingFrames
// such frames. swing_clearance adds it to every fast toe, faded in from
// kScuffSpeed to kSwingFast and out below kLiftSpeed, so lift-off and
// landing keep their heights; at the generated rate and again after
// resampling (the spline and the re-timing left the swing 1 cm under
// the target at 30 fps). mg eval, default model: swing height within the
// style's real takes 206 -> 443 of 448 walks, toes under 3 cm 1 % (active),
// 4 % (feminine), 7 % (youthful); knee range 446 -> 447, strides 433 ->
// 432, scuff 447 -> 446, hover 263 -> 262, style accuracy 94.1 -> 94.4 %;
// wide: swing height 305 -> 610 of 672, contact speed 634 -> 639, knee
// range 657 -> 662, strides 580 -> 584, hover 363 -> 354, tiptoe 613 ->
// 617, accuracy 67.3 -> 66.2 %. Dilated like the clearance: hover 263 ->
// 223 (lifting toes next to a contact); measured before the locks: the
// cleanup lowered the swings after it; a cap of 3 cm: marching (real
// 24.5 cm) 15 walks fewer. The cap is a third of the target where that is
// more (of both models' styles, only marching's high knees and
// michael-jackson's swings at 1.4-1.8 m/s, 11-13 cm): wide, swing height
// 614 -> 622, knee range 661 -> 666 (marching's seed 3 at 91-94 degrees,
// 0.7 x real 94.9: raised 5 of its 6 cm short), strides 581 -> 582, the
// rest unchanged; default model unchanged. 8 cm for every style: 2 more
// walks over the 30/15 fps acceleration ratio (catwalk and michael-jackson
// at 1.8 m/s, whose swing target grows with speed).
constexpr double kMaxSwingRaise = 0.05, kMaxSwingRaiseShare = 1.0 / 3;
constexpr int kMinSwingFrames = 8;
double swing_raise(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, const Vec3* positions, int T, int J, double fps, double target) {
  if (!(target > 0)) return 0;
  const int toe = gj.toe[side];
  std::vector<double> h;
  for (int f = 0; f < T; ++f) {
    const Vec3 v = joint_velocity(positions, J, toe, T, f, fps);
    if (!contact[f] && std::hypot(v.x, v.z) > kSwingFast) h.push_back(positions[static_cast<size_t>(f) * J + toe].y);
  }
  if (static_cast<int>(h.size()) < kMinSwingFrames) return 0;
  std::nth_element(h.begin(), h.begin() + h.size() / 4, h.end());
  return std::clamp(target - h[h.size() / 4], 0.0, std::max(kMaxSwingRaise, kMaxSwingRaiseShare * target));
}

// A swinging toe keeps off the floor: in the Bandai-Namco takes a toe
// moving faster than 1 m/s is at least 1.0-1.5 cm up in 95 % of frames (0.2-
// 0.9 cm in 99 %; lower than kScuffHeight in 0.4 %), while the network's
// fast walks dragged it along the floor (default model, drawn walks at 30
// fps: 4.2 % of such frames, toes at 0 cm moving at up to 8 m/s; wide
// model 6.4 %). Outside its contacts a toe moving at v is lifted to at least
// `clear` times smoothstep((v - kLiftSpeed) / kLiftSpeed), the lift dilated
// over +-r frames (r = fps / 15) and then averaged over a triangle as wide
// (so no lower than needed, and smooth). It runs before the swings are
// re-timed (after them: one walk with a toe past 100 m/s^2 at 30 fps).
// kSwingClearance at the generated rate, half of it again after
// resampling: mg eval, toe scuff at 30 fps 4.2 -> 0.002 % (wide: 6.4 ->
// 0.02 %), walks within their style's real scuff 207 -> 446 of 448; the
// full clearance after resampling too: one walk with a spike. A style
// whose real swings stay higher (GaitStyle::swing_clear, the 5th percentile
// of its takes' fast toes: 0.4-3.4 cm in the Bandai-Namco styles) is held
// to that instead: the network's active, feminine, giant, masculine,
// musical, proud and youthful skimmed the floor (of their toe frames faster
// than 2 m/s, 30-39 % under 3 cm; real 3-28 %). mg eval, default model:
// scuff 446 -> 447 and tiptoe 445 -> 446 of 448 walks, drawn-path style
// accuracy 93.4 -> 94.1 %, the rest unchanged. (kSwingClearance: walk.h.)
// Then each fast toe is raised by `raise` (see swing_raise) the same way.
bool swing_clearance(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, Vec3* positions, int T, int J, double fps, double clear,
                     double raise) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  auto smooth = [](double x) { x = std::clamp(x, 0.0, 1.0); return x * x * (3 - 2 * x); };
  std::vector<double> need(T, 0.0), up(T, 0.0), lifting(T, 0.0);
  for (int f = 0; f < T; ++f) {
    if (contact[f]) continue;
    const Vec3 v = joint_velocity(positions, J, toe, T, f, fps);
    const double speed = std::hypot(v.x, v.z);
    lifting[f] = smooth((speed - kLiftSpeed) / kLiftSpeed);
    need[f] = std::max(0.0, clear * lifting[f] - P(f, toe).y);
    up[f] = raise * smooth((speed - kScuffSpeed) / (kSwingFast - kScuffSpeed));
  }
  const std::vector<double> clearance = dilate_smooth(need, fps);
  // Each run of lifted frames by raise_toe (a knee near straight, as at the
  // end of a swing, keeps its extension: lifting the leg always cost the
  // wide model 7 walks of knee range), or by lifting the leg where the pitch
  // would accelerate the leg past kSwingAccel, faster than before and than
  // the lift does (pitching always: angry at 1.9 m/s on the corners, a toe
  // at 135 m/s^2 at 30 fps). A run whose calmer way still accelerates the
  // leg past kLiftAccel (a margin under the 100 m/s^2 of a spike frame),
  // and faster than before, is lifted a quarter less
  // each time, or not at all: the wide model's active (clearance 2.7 cm)
  // had a toe at 104 m/s^2 at 30 fps where the export's half clearance
  // pitched a swing that dipped to 1.3 cm. mg eval: the default model
  // unchanged; the wide model with its stance and clearance metadata,
  // spike-free walks 662 -> 664 of 672, strides 577 -> 580, scuff 658 -> 654.
  bool moved = false;
  LegFrames saved(gj, side, positions, J);
  auto lift_runs = [&](const std::vector<double>& lift) {
    for_each_run(lift, [&](int a, int b) {
      const int lo = std::max(a - 2, 0), hi = std::min(b + 1, T - 1);  // the frames whose acceleration the lift moves: a - 1 .. b
      const double before = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
      saved.save(a, b);
      auto pitch = [&](double scale) {
        for (int f = a; f < b; ++f) raise_toe(gj, side, &P(f, 0), P(f, toe).y + scale * lift[f]);
      };
      auto calmer = [&](double scale) {  // the calmer of the two ways; the peak it leaves
        pitch(scale);
        const double pitched = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
        if (pitched <= kSwingAccel || pitched <= before) return pitched;
        saved.restore();
        for (int f = a; f < b; ++f) leg_move(gj, side, &P(f, 0), Vec3{0, scale * lift[f], 0});
        const double lifted = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
        if (lifted < pitched) return lifted;
        saved.restore(), pitch(scale);
        return pitched;
      };
      for (double scale = 1; calmer(scale) > std::max(kLiftAccel, before); scale -= 0.25) {
        saved.restore();
        if (scale <= 0.25) return;
      }
      moved = true;
    });
  };
  std::vector<double> y0(T);
  for (int f = 0; f < T; ++f) y0[f] = P(f, toe).y;
  lift_runs(clearance);
  if (raise > 0) {  // then the raise (swing_raise), on its own: what the clearance lifted counts
    up = triangle_smooth(up, fps);
    for (int f = 0; f < T; ++f) up[f] = std::max(0.0, y0[f] + up[f] * lifting[f] - P(f, toe).y);
    lift_runs(up);
  }
  return moved;
}

// Heels above the floor: the Bandai-Namco takes' ankles are never lower than
// 6.9 cm (7.5 with the foot flat; as much through the export's spline),
// while the exported walks' dipped 1.4 cm lower (the median over mg eval's
// walks of their 1st percentile): at a landing the foot turned heel-down
// past flat for a frame or two, the heel through the floor, where the rigid
// solve after the spline gave the fast-turning shin back its length. On the
// export's frames (only: see below), an ankle lower than its style's
// (GaitStyle::ankle_floor, its takes' 1st percentile) above a toe slower
// than kHeelToeSpeed is raised to it by turning the foot about the toe (the ankle onto the sphere
// about it, nearest its place; the knee by IK); a run of such frames whose
// leg would then accelerate past kLiftAccel, and more than before, is left
// as it was. mg eval, default model: ankle height within the style's real
// takes 2 -> 172 of 448 walks (the median shortfall 1.4 -> 0.3 cm), the
// rest unchanged; wide: 170 -> 259 of 672 (1.7 -> 0.8 cm), knee range 662
// -> 659 (0.5-0.9 degrees off three walks), the rest unchanged. On the
// walk's own generated frames too (before the spline): strides 432 -> 440
// but wide scuff 654 -> 642; turning about the toe at fast toes too: scuff
// 447 -> 445; the lift smoothed over neighbouring frames or
// no guard: spikes (the dip is one frame at the landing's impact, where a
// straight knee moves sqrt(2 L dy) for dy). Over a faster toe (a swing: the
// foot passes the floor flat and low, masculine's ankle at 6 cm with the
// toe 1.5 cm up at 4.4 m/s) the leg is lifted by the shortfall instead,
// guarded the same way: bar 16 172 -> 221 of 448 walks, swing height 443 ->
// 444, the rest unchanged; wide 259 -> 300 of 672, the rest unchanged
// (the lift dilated and smoothed: 214; faded in from 2 m/s: 178). Most
// runs it leaves are late swings with the knee near straight, where a 1.5
// cm lift moves the knee 6 cm and the leg past 100 m/s^2. A run the whole
// lift would accelerate too much gets 3/4, 1/2 or 1/4 of it (as
// swing_clearance): bar 16 221 -> 226, scuff 446 -> 447, the mean
// shortfall 0.48 -> 0.32 cm (p90 1.62 -> 1.07); wide 300 -> 301.
constexpr double kHeelToeSpeed = 1.0;
bool heels_above_floor(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps, double floor) {
  if (!(floor > 0)) return false;
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int ankle = gj.ankle[side], toe = gj.toe[side];
  std::vector<double> need(T, 0.0), swing(T, 0.0);
  for (int f = 0; f < T; ++f) {
    const Vec3 v = joint_velocity(positions, J, toe, T, f, fps);
    (std::hypot(v.x, v.z) < kHeelToeSpeed ? need : swing)[f] = std::max(0.0, floor - P(f, ankle).y);
  }
  bool moved = false;
  LegFrames saved(gj, side, positions, J);
  // Each run by the whole amount, or a quarter less each time it would
  // accelerate the leg too much, or not at all.
  for_each_run(need, [&](int a, int b) {
    moved |= guarded_move(gj, side, positions, T, J, fps, saved, a, b, [&](int f, double scale) { heel_up(gj, side, &P(f, 0), scale * need[f]); });
  });
  for_each_run(swing, [&](int a, int b) {
    moved |= guarded_move(gj, side, positions, T, J, fps, saved, a, b, [&](int f, double scale) { leg_move(gj, side, &P(f, 0), Vec3{0, scale * swing[f], 0}); });
  });
  return moved;
}

// A toe leaves and meets the floor moving: in the Bandai-Namco takes (15
// fps) a toe 2-6 cm up has risen at most 0.65-1.81 times as far as it has
// travelled along the floor since it was last on it (p99 per style) and
// is at most 1.3-2.4 times its travel to where it next lands, while the
// cleanup's toes rose and fell in place (the lock holds a lifting toe's
// ground position: p99 9-23 and 2-34, a foot lifted straight up, then
// swung). Each toe is held to kToeRise times its travel since it was last
// below kToeFloor and kToeLand times its travel to the next such frame (the
// real takes' p99s, the median over styles; the amount dilated and
// triangle-averaged over +-fps/15 frames, so smooth, and faded out as the
// toe speeds from kLiftSpeed to kScuffSpeed, so a swing is not lowered onto
// the floor), by turning the foot about the toe (heel up, as at toe-off),
// never past kMaxFootPitch (gait.h: beyond it the foot stands on tiptoe,
// which real takes hardly do). mg eval, default model: toe hover (gait.h)
// within the style's real takes' 70 -> 174 of 448 walks, tiptoe 70 -> 56,
// toe float 442 -> 448, the rest unchanged (style accuracy 86.9 -> 87.2
// %). Without the pitch bound: hover 319, but the foot left the floor at
// 59-79 degrees (median per style; the lock's 51-74, the network's own
// 42-66, real takes 43-60), standing on tiptoe; rise and land 2.5 and 3 (unbounded): hover 259; no
// speed fade: contact speed 447, scuff 446 (active at 1.8 m/s on the
// circle); pitching the foot about the ankle instead of the toe (the toe
// swings back under it): contact speed 424, scuff 399.
constexpr double kToeFloor = 0.005, kToeRise = 1.1, kToeLand = 2.0;
void steep_toes(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int toe = gj.toe[side], ankle = gj.ankle[side];
  std::vector<double> travel(T, 0.0), down(T, 0.0);
  for (int f = 1; f < T; ++f) {
    const Vec3 d = P(f, toe) - P(f - 1, toe);
    travel[f] = travel[f - 1] + std::hypot(d.x, d.z);
  }
  std::vector<int> next(T, -1);
  for (int f = T - 1, n = -1; f >= 0; --f) next[f] = n = P(f, toe).y < kToeFloor ? f : n;
  for (int f = 0, last = -1; f < T; ++f) {
    const double y = P(f, toe).y;
    if (y < kToeFloor) { last = f; continue; }
    double cap = 1e9;
    if (last >= 0) cap = std::min(cap, kToeRise * (travel[f] - travel[last]));
    if (next[f] >= 0) cap = std::min(cap, kToeLand * (travel[next[f]] - travel[f]));
    down[f] = std::max(0.0, y - std::max(cap, kToeFloor));
  }
  const std::vector<double> lower = dilate_smooth(down, fps);
  for (int f = 0; f < T; ++f) {
    const int a0 = std::max(f - 1, 0), a1 = std::min(f + 1, T - 1);
    const double v = (travel[a1] - travel[a0]) * fps / std::max(a1 - a0, 1);
    const double x = std::clamp((v - kLiftSpeed) / (kScuffSpeed - kLiftSpeed), 0.0, 1.0);
    const double dy = std::min(lower[f] * (1 - x * x * (3 - 2 * x)), P(f, toe).y);
    if (dy <= 1e-9) continue;
    // The toe lowered in place, the ankle onto the sphere about it nearest
    // where it was (the foot turning about the toe), the knee by IK; where
    // the leg cannot reach, the toe stays the bone's length from the ankle.
    // No steeper than kMaxFootPitch: the lowering halved until the foot is
    // (up to 5 times; else the frame is left as it was).
    const Vec3 a = P(f, ankle), k0 = P(f, gj.knee[side]), t0 = P(f, toe);
    const double len = norm(t0 - a);
    for (int it = 0; it < 6; ++it) {
      const Vec3 t = t0 - Vec3{0, dy * std::ldexp(1.0, -it), 0};
      P(f, gj.knee[side]) = k0, P(f, ankle) = a;
      two_bone_ik(P(f, gj.hip[side]), &P(f, gj.knee[side]), &P(f, ankle), t + unitv(a - t) * len, nullptr, &t);
      P(f, toe) = P(f, ankle) + unitv(t - P(f, ankle)) * len;
      if (foot_pitch(P(f, ankle), P(f, toe)) <= kMaxFootPitch) break;
      if (it == 5) P(f, gj.knee[side]) = k0, P(f, ankle) = a, P(f, toe) = t0;
    }
  }
}

// No foot on tiptoe: where a toe within kTiptoeHeight of the floor has its
// foot pitched past kFlatPitch (under gait.h's kMaxFootPitch), the foot
// turns about the ankle to kFlatPitch (fading out as the toe rises from 1
// to 2 kTiptoeHeight): the toe leaves the floor a little earlier, forward
// and up. The network stood on tiptoe in 0.1-1 % of its toe frames
// (default model, drawn walks at 30 fps), real takes of most styles never.
// A run of turned frames whose toe would then accelerate past kFlatAccel
// (m/s^2; real takes' p99 over all joints 14-51), and more than before, is
// left as it was (a fast swing skimming the floor: angry on the corners).
// It runs at the generated rate and again on the export's spline.
// mg eval, default model: tiptoe bar 221 -> 445 of 448 walks, toe hover 270
// -> 263, scuff 447 -> 446, walks passing every bar in the styles with >= 20
// s of data 67 -> 168 of 280, the bars unchanged; wide: tiptoe 221
// -> 604 of 672, hover 320 -> 306, contact speed 635 -> 632, strides 577 ->
// 583. The turn dilated and smoothed over +-fps/15 frames: default contact
// speed 448 -> 446 (active, the toe moved forward over more frames); no
// accel guard: a spike (angry); about the toe (ankle lowered by IK): 45
// walks with a spike.
constexpr double kFlatPitch = 70, kFlatAccel = 60;
bool flat_tiptoes(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int toe = gj.toe[side], ankle = gj.ankle[side];
  auto pitch = [&](int f) { return foot_pitch(P(f, ankle), P(f, toe)); };
  std::vector<double> turn(T, 0.0);  // degrees
  for (int f = 0; f < T; ++f) {
    const double x = std::clamp(2 - P(f, toe).y / kTiptoeHeight, 0.0, 1.0);
    turn[f] = std::max(0.0, pitch(f) - kFlatPitch) * x * x * (3 - 2 * x);
  }
  bool moved = false;
  std::vector<Vec3> saved;
  for_each_run(turn, [&](int a, int b) {
    const int lo = std::max(a - 2, 0), hi = std::min(b + 1, T - 1);
    const double before = peak_accel(positions, J, fps, lo, hi, {toe});
    saved.clear();
    for (int f = a; f < b; ++f) {
      saved.push_back(P(f, toe));
      const Vec3 d = P(f, toe) - P(f, ankle);
      const double h = std::hypot(d.x, d.z), r = (pitch(f) - turn[f]) * kPi / 180;
      if (h > 1e-9) P(f, toe) = P(f, ankle) + Vec3{d.x / h * std::cos(r), -std::sin(r), d.z / h * std::cos(r)} * norm(d);
    }
    const double after = peak_accel(positions, J, fps, lo, hi, {toe});
    if (after > kFlatAccel && after > before)
      for (int f = a; f < b; ++f) P(f, toe) = saved[f - a];
    else
      moved = true;
  });
  return moved;
}

}  // namespace mg
