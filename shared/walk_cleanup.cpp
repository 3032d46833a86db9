// walk_cleanup.cpp: the foot cleanup (walk_foot_cleanup in walk.h).
#include <algorithm>
#include <cmath>

#include "walk.h"
#include "walk_legs.h"

namespace mg {

namespace {

// A toe rising faster than kStanceRise (m/s) is not locked at phases
// where its style's real takes have that foot planted in less than
// kStanceGate of their frames, now and kStanceLead cycles later (GaitStyle::
// stance): the lock held such lifting toes in place, a foot raised straight
// up. mg eval, default model retrained with the stance foot loss, against
// no gate: toe hover 241 -> 270 of 448, strides 430 -> 433, scuff 446 ->
// 447, tiptoe 222 -> 221, the rest equal. Gating every toe, rising or not:
// hover 309 and tiptoe 263, but contact speed 448 -> 441 (the network's
// late feet slide unlocked: active's corners at 1.8 m/s 15.5 cm/s); a rise
// of 0.05 / 0.15 / 0.3 / 0.6 m/s: contact 444 / 444 / 447 / 448, hover 312
// / 310 / 296 / 252.
constexpr double kStanceGate = 0.25, kStanceLead = 0.1, kStanceRise = 0.45;

// A planted toe's height is bounded to this share of lock_residual (the
// real takes' still toes: median height 0-5 mm).
constexpr double kHeightResidual = 0.1;

// A planted toe is the support while the other foot is off the floor, and
// is held onto it then, whether still or not, except in its contact's last
// kSupportTail frames (where it starts to lift). Fast walks of slow styles
// slid their stance toe at 0.15-0.5 m/s, 1-3 cm up while the other foot
// swung: mg eval, default model, toe float bar 431 -> 443 of 448 (held
// to the end of each contact: 445, but the contact-speed bar 447 -> 442:
// the toes pulled down as they lift move into the floor band; a tail of
// 1 frame: 444 and 445), contact speed 447 -> 446 (active and happy at
// 1.8 m/s on the circle: 15.0 and 15.5 cm/s, happy's real takes 15.4;
// angry's miss at 1.9 m/s went), the rest unchanged.
constexpr int kSupportTail = 2;

// A walk always has a foot down: where neither toe is planted for more than
// kMaxFlight generated frames, the slower toe (over that run) is planted in
// the run's frames where it is below kSupportReach and slower than
// contact_speed, and the lock then holds it on the floor as the support.
// The network hovered a foot for whole steps in styles whose takes never
// leave the floor (wide model, 30 fps frames with both toes above 3 cm:
// marching 25-36 % in runs of up to 23 frames, its takes 2.7 %, at most 2
// frames at 15 fps; depressed 7-40 %, its takes 0). The lower toe over the
// run picked the swinging foot where it started and ended low; the slower
// one is the support. mg eval, wide model: flight (bar 17) 591 -> 623 of
// 672 walks (marching's misses 23 -> 4: at 1.4-1.8 m/s it jogs, toes past
// contact_speed), toe float 613 -> 632, toes still 666 -> 668, contact
// speed 646 -> 650, the >= 20 s styles' issue bars 416 -> 418 of 420, but
// heels 431 -> 426 (marching 9 -> 17 walks, most by under 5 mm; without
// heel_up 414, ankles to -3 cm); default model: no walk changed.
constexpr int kMaxFlight = 2;

constexpr double kSupportReach = 0.15;  // m
void support_flights(const GaitJoints& gj, const Vec3* P, int T, int J, const std::vector<double>* speed, double contact_speed,
                     std::vector<uint8_t>* planted, std::vector<uint8_t>* filled) {
  filled[0].assign(T, 0);
  filled[1].assign(T, 0);
  auto y = [&](int f, int side) { return P[static_cast<size_t>(f) * J + gj.toe[side]].y; };
  for (int a = 0; a < T;) {
    if (planted[0][a] || planted[1][a]) { ++a; continue; }
    int b = a;
    while (b < T && !planted[0][b] && !planted[1][b]) ++b;
    if (b - a > kMaxFlight) {
      double v[2] = {0, 0};
      for (int f = a; f < b; ++f) v[0] += speed[0][f], v[1] += speed[1][f];
      const int k = v[1] < v[0];
      for (int f = a; f < b; ++f) planted[k][f] = filled[k][f] = y(f, k) < kSupportReach && speed[k][f] < contact_speed;
    }
    a = b;
  }
}

// Walking always has a foot down: where the network holds both toes above
// the floor (fast walks of slow styles floated 1-2 cm), the whole body is
// lowered by g <= the lower toe's height: that height eroded over
// +-kGroundFrames, then averaged over as many (each average is of values no
// larger than the height at its centre, so no toe goes below the floor, and
// g is smooth). A rigid move: bone lengths stay.
constexpr int kGroundFrames = 2;
void ground_body(const GaitJoints& gj, Vec3* positions, int frames, int J) {
  const int r = kGroundFrames;
  std::vector<double> low(frames), eroded(frames);
  for (int f = 0; f < frames; ++f) {
    const Vec3* P = positions + static_cast<size_t>(f) * J;
    low[f] = std::max(0.0, std::min(P[gj.toe[0]].y, P[gj.toe[1]].y));
  }
  for (int f = 0; f < frames; ++f) {
    double m = low[f];
    for (int k = std::max(0, f - r); k <= std::min(frames - 1, f + r); ++k) m = std::min(m, low[k]);
    eroded[f] = m;
  }
  for (int f = 0; f < frames; ++f) {
    double sum = 0, wsum = 0;
    for (int k = std::max(0, f - r); k <= std::min(frames - 1, f + r); ++k) {
      const double wk = r + 1 - std::abs(k - f);  // triangular
      sum += wk * eroded[k];
      wsum += wk;
    }
    Vec3* P = positions + static_cast<size_t>(f) * J;
    for (int j = 0; j < J; ++j) P[j].y -= sum / wsum;
  }
}

// m/s^2: a lock's blend-in that accelerates the leg past this is eased (see walk_foot_cleanup).
constexpr double kLandAccel = 40;

// A swing between two contacts whose toe accelerates past kSwingAccel
// (m/s^2 at the generated rate; real takes' 15 fps p99 over all joints:
// 14-51) is re-timed: the foot keeps its path but moves along it by a
// quintic in the swing's time share u that keeps the network's speed at
// both ends, with no acceleration there (the minimum-jerk profile 10 u^3 -
// 15 u^4 + 6 u^5 of Flash and Hogan, J. Neurosci. 5:1688, 1985, plus the
// quintic Hermite terms of the end speeds). The network's fast swings
// snapped forward at their end (normal at 1.8 m/s: the toe 8 cm up slowing
// from 6.4 to 3.0 m/s in a 30 fps frame, 102-109 m/s^2), and the locks'
// blends, pulling a short swing's first frames back to the last anchor and
// its last ones on to the next, sharpened others (angry on the corners:
// peak toe speed 6.2 -> 8.5 m/s). So this runs after the locks. The knee
// follows by two-bone IK with the re-timed pose's knee as its pole; a
// swing whose leg (knee, ankle or toe) would accelerate no less than
// before is left as it was. mg eval, spike-free walks: default 445 -> 448
// of 448 (re-timed before the locks: 447), wide 650 -> 659 of 672; strides
// 362 -> 364; wide: knee at any speed 643 -> 644, contact speed 633 ->
// 632; the rest unchanged. Later, with seeds that differ like takes
// (default model, threshold 60 -> 40): strides 410 -> 418, walks passing
// every bar in the styles with >= 20 s of data 243 -> 249 of 280, drawn-
// path style accuracy 89.1 -> 88.4 %, the rest unchanged.
// The swing of `side` from its last contact frame a to its next first b.
void retime_swing(const GaitJoints& gj, int side, Vec3* positions, int J, double fps, int a, int b) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int n = b - a, knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  if (n < 3) return;
  if (peak_accel(positions, J, fps, a, b, {toe}) <= kSwingAccel) return;
  std::vector<double> len(n + 1, 0);
  std::vector<Vec3> kn(n + 1), an(n + 1), to(n + 1);
  for (int k = 0; k <= n; ++k) kn[k] = P(a + k, knee), an[k] = P(a + k, ankle), to[k] = P(a + k, toe);
  for (int k = 1; k <= n; ++k) len[k] = len[k - 1] + norm(an[k] - an[k - 1]);
  if (len[n] < 1e-6) return;
  const double before = peak_accel(positions, J, fps, a, b, {knee, ankle, toe}), bone = norm(to[0] - an[0]);
  const double v0 = (len[1] - len[0]) / len[n] * n, v1 = (len[n] - len[n - 1]) / len[n] * n;  // progress per unit u at the ends
  double prev = 0;
  for (int k = 1; k < n; ++k) {
    const double u = double(k) / n, u3 = u * u * u, u4 = u3 * u, u5 = u4 * u;
    const double q = std::clamp(10 * u3 - 15 * u4 + 6 * u5 + v0 * (u - 6 * u3 + 8 * u4 - 3 * u5) + v1 * (-4 * u3 + 7 * u4 - 3 * u5), prev, 1.0);
    prev = q;
    // The network's pose where its ankle had covered q of the path.
    int i = 0;
    while (i + 1 < n && len[i + 1] < q * len[n]) ++i;
    const double seg = len[i + 1] - len[i], x = seg > 1e-12 ? std::clamp((q * len[n] - len[i]) / seg, 0.0, 1.0) : 0.0;
    const Vec3 na = an[i] + (an[i + 1] - an[i]) * x, off = (to[i] + (to[i + 1] - to[i]) * x) - na;
    Vec3* Pf = &P(a + k, 0);
    const Vec3 pole = kn[i] + (kn[i + 1] - kn[i]) * x;
    two_bone_ik(Pf[gj.hip[side]], &Pf[knee], &Pf[ankle], na, &pole);
    Pf[toe] = Pf[ankle] + off * (bone / std::max(norm(off), 1e-9));
  }
  if (peak_accel(positions, J, fps, a, b, {knee, ankle, toe}) < before) return;
  for (int k = 1; k < n; ++k) P(a + k, knee) = kn[k], P(a + k, ankle) = an[k], P(a + k, toe) = to[k];
}

// A knee that pops to the other side of its hip-ankle line for a frame
// (past kKneePop m/s^2 at the generated rate, bent back where the frames
// either side bend it forward): an IK of the cleanup took its bend plane
// from a knee millimetres off that line. It is turned about the line to
// its neighbours' side, hip, ankle and bone lengths kept. Wide model:
// marching and clumsy knees bent 11-14 cm back for one frame, 103-123
// m/s^2 at 30 fps.
constexpr double kKneePop = 60;
void unflip_knees(const GaitJoints& gj, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  for (int side = 0; side < 2; ++side) {
    const int hip = gj.hip[side], knee = gj.knee[side], ankle = gj.ankle[side];
    auto bend = [&](int f) {  // the knee's offset from its hip-ankle line
      const Vec3 u = unitv(P(f, ankle) - P(f, hip)), k = P(f, knee) - P(f, hip);
      return k - u * dot(k, u);
    };
    for (int f = 1; f + 1 < T; ++f) {
      if (peak_accel(positions, J, fps, f - 1, f + 1, {knee}) <= kKneePop) continue;
      const Vec3 around = bend(f - 1) + bend(f + 1);
      if (dot(bend(f), around) >= 0) continue;
      const Vec3 pole = P(f, hip) + around, target = P(f, ankle);
      two_bone_ik(P(f, hip), &P(f, knee), &P(f, ankle), target, &pole);
    }
  }
}

// An arm that flicks (a hand past kArmAccel m/s^2 at the generated rate;
// the Bandai-Namco takes' hands: p99.9 52, one frame of 114 000 at 63.5) is
// eased there: the elbow's and hand's offsets from the shoulder averaged
// over [1 2 1] at the flick and a frame either side, up to kArmPasses times,
// the bone lengths put back after each pass. Where the take drifted more
// (style_track), hands flicked past 100 m/s^2 at 30 fps: default model at
// drift 0.85, 4 walks (active, musical), none once eased; wide model at 1.0,
// spike-free walks 657 -> 664 of 672.
constexpr double kArmAccel = 60;
constexpr int kArmPasses = 3;
void ease_arms(const Skeleton& s, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  for (const char* side : {"Left", "Right"}) {
    const ArmJoints aj = arm_joints(s, side);
    if (!aj.ok() || T < 3) continue;
    const int arm = aj.arm, fore = aj.fore, hand = aj.hand;
    for (int pass = 0; pass < kArmPasses; ++pass) {
      std::vector<uint8_t> ease(T, 0);
      bool any = false;
      for (int f = 1; f + 1 < T; ++f)
        if (norm(P(f + 1, hand) - P(f, hand) * 2 + P(f - 1, hand)) * fps * fps > kArmAccel) ease[f - 1] = ease[f] = ease[f + 1] = 1, any = true;
      if (!any) break;
      std::vector<Vec3> e(T), h(T);
      for (int f = 0; f < T; ++f) e[f] = P(f, fore) - P(f, arm), h[f] = P(f, hand) - P(f, arm);
      for (int f = 1; f + 1 < T; ++f) {
        if (!ease[f]) continue;
        const Vec3 ef = (e[f - 1] + e[f] * 2.0 + e[f + 1]) * 0.25, hf = (h[f - 1] + h[f] * 2.0 + h[f + 1]) * 0.25;
        const double l1 = norm(e[f]), l2 = norm(h[f] - e[f]);
        const Vec3 elbow = P(f, arm) + unitv(ef) * l1;
        P(f, hand) = elbow + unitv(P(f, arm) + hf - elbow) * l2;
        P(f, fore) = elbow;
      }
    }
  }
}

// Bends each swing's knee further by gain (gait_knee_gain): (gain - 1) times
// its flexion above the line joining the flexion at the swing's ends (the
// frames either side of it, in contact), the shank and foot turned about
// the knee in the leg's plane, so the thigh, the contacts and the bones'
// lengths are kept and the swing's own timing shapes the bend; only while
// the other foot is down (planted, its toe under kFlightHeight; smoothed
// over a generated frame), so the earlier lift leaves no frame without a
// foot on the floor. A swing whose leg would then accelerate past
// kLiftAccel, and faster than before, gets 3/4, 1/2 or 1/4 of it, or none
// (as swing_clearance). mg eval, wide model: knee bar 670 -> 672 of 672
// (sad at 1.8 m/s 56.0 / 53.2 -> 64.9 / 60.5 degrees, bar 56.6), contact
// speed 650 -> 651, heels 445 -> 446; default model: bars unchanged (sad
// at 1.8 m/s 52.6 -> 60.1). Bending while the other toe is up too: default
// flight bar 443 -> 442.
void bend_swing_knees(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, const std::vector<uint8_t>& other, Vec3* positions, int T, int J,
                      double fps, double gain) {
  if (!(gain > 1)) return;
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int hip = gj.hip[side], knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  std::vector<double> down(T);
  for (int f = 0; f < T; ++f) down[f] = other[f] && P(f, gj.toe[1 - side]).y < kFlightHeight;
  down = triangle_smooth(down, fps);
  auto flex = [&](int f) {
    const Vec3 a = P(f, knee) - P(f, hip), b = P(f, ankle) - P(f, knee);
    return std::acos(std::clamp(dot(a, b) / std::max(norm(a) * norm(b), 1e-12), -1.0, 1.0));
  };
  LegFrames saved(gj, side, positions, J);
  std::vector<double> swing(T), bend(T, 0.0);
  for (int f = 0; f < T; ++f) swing[f] = !contact[f];
  for_each_run(swing, [&](int a, int b) {
    const int e0 = std::max(a - 1, 0), e1 = std::min(b, T - 1);
    const double f0 = flex(e0), f1 = flex(e1);
    for (int f = a; f < b; ++f) bend[f] = (gain - 1) * down[f] * std::max(0.0, flex(f) - (f0 + (f1 - f0) * (f - e0) / std::max(e1 - e0, 1)));
    guarded_move(gj, side, positions, T, J, fps, saved, a, b, [&](int f, double scale) {
      const Vec3 n = cross(P(f, knee) - P(f, hip), P(f, ankle) - P(f, knee));
      if (bend[f] <= 0 || norm(n) < 1e-9) return;
      const Quat q = quat_axis_angle(unitv(n), scale * bend[f]);
      P(f, ankle) = P(f, knee) + rotate(q, P(f, ankle) - P(f, knee));
      P(f, toe) = P(f, knee) + rotate(q, P(f, toe) - P(f, knee));
    });
  });
}

}  // namespace

void walk_foot_cleanup(const Skeleton& s, const WalkOptions& opt, Walk* w) {
  const int T = w->frames, J = w->joints;
  w->contact.assign(static_cast<size_t>(T) * 2, 0);
  GaitJoints gj = gait_joints(s);
  if (!gj.ok || T < 3) return;
  auto P = [&](int f, int j) -> Vec3& { return w->positions[static_cast<size_t>(f) * J + j]; };
  if (opt.foot_cleanup) ground_body(gj, w->positions.data(), T, J);
  // Planted: the toe near the floor and not swinging (a swinging toe that
  // skims the floor moves at 2 m/s and more; a planted one that slides, far
  // slower), and not a toe lifting off out of phase (kStanceRise).
  std::vector<uint8_t> planted[2];
  std::vector<double> speeds[2];             // m/s, horizontal
  std::vector<std::pair<int, int>> segs[2];  // contacts, [begin, end)
  for (int side = 0; side < 2; ++side) {
    const int toe = gj.toe[side];
    std::vector<uint8_t>& c = planted[side];
    std::vector<double>& speed = speeds[side];
    c.assign(T, 0);
    speed.assign(T, 0);
    for (int f = 0; f < T; ++f) {
      const Vec3 v = joint_velocity(w->positions.data(), J, toe, T, f, w->fps);
      speed[f] = std::hypot(v.x, v.z);
      const bool when = w->phase.size() != static_cast<size_t>(T) || v.y <= kStanceRise ||
                        std::max(gait_planted(opt.gait.gait.stance, side, w->phase[f]), gait_planted(opt.gait.gait.stance, side, w->phase[f] + kStanceLead)) >= kStanceGate;
      c[f] = P(f, toe).y < opt.contact_height && speed[f] < opt.contact_speed && when;
    }
  }
  auto mend = [&](std::vector<uint8_t>& c) {  // fill one-frame gaps, drop one-frame contacts
    for (int f = 1; f + 1 < T; ++f)
      if (!c[f] && c[f - 1] && c[f + 1]) c[f] = 1;
    for (int f = 1; f + 1 < T; ++f)
      if (c[f] && !c[f - 1] && !c[f + 1]) c[f] = 0;
  };
  for (std::vector<uint8_t>& c : planted) mend(c);
  std::vector<uint8_t> filled[2];
  if (opt.foot_cleanup) {
    support_flights(gj, w->positions.data(), T, J, speeds, opt.contact_speed, planted, filled);
    for (std::vector<uint8_t>& c : planted) mend(c);
  }
  for (int side = 0; side < 2; ++side) {
    const std::vector<uint8_t>& c = planted[side];
    for (int f = 0; f < T;) {
      if (!c[f]) { ++f; continue; }
      int e = f;
      while (e < T && c[e]) ++e;
      segs[side].push_back({f, e});
      f = e;
    }
    for (const auto& sg : segs[side])
      for (int k = sg.first; k < sg.second; ++k) w->contact[static_cast<size_t>(k) * 2 + side] = 1;
  }
  if (!opt.foot_cleanup) return;
  w->cleaned = true;
  w->swing_clear = std::max(kSwingClearance, opt.gait.gait.swing_clear);
  w->swing_height = opt.gait.gait.swing_height;
  double knee_gain = 1;
  if (T > 1 && w->path.size() == static_cast<size_t>(T)) {  // the style's swing height and knee bend at the walk's median speed
    std::vector<double> v(T - 1);
    for (int f = 0; f + 1 < T; ++f) v[f] = std::hypot(w->path[f + 1].x - w->path[f].x, w->path[f + 1].z - w->path[f].z) * w->fps;
    const double speed = percentile(std::move(v), 0.5);
    w->swing_height = gait_swing_height(opt.gait.gait, speed);  // raised by the export
    knee_gain = gait_knee_gain(opt.gait.gait, speed);
  }
  w->knee_gain = knee_gain;
  w->ankle_floor = opt.gait.gait.ankle_floor;
  for (int side = 0; side < 2; ++side) {
    const int toe = gj.toe[side];
    const std::vector<double>& speed = speeds[side];
    const std::vector<uint8_t>& other = planted[1 - side];
    const std::vector<std::pair<int, int>>& seg = segs[side];
    // Each contact locks the toe (on the floor) at its mean ground position,
    // blended in and out with a smoothstep over at most blend_frames, and
    // never past half the gap to the next contact, so locks never overlap
    // and the correction has no jump. Out over at most a third of it: the
    // blend pulls the lifting toe back toward its anchor, and over half of
    // a fast walk's short swing it held the knee straighter (sad at 1.8 m/s:
    // the knees' 95th percentile 54.0 / 62.5 degrees before the lock, 49.9 /
    // 57.2 after); where that jerks the leg past kLiftAccel, half. mg eval,
    // default model: knee bar 447 -> 448 of 448 walks (sad at 1.8 m/s on
    // the circle 48.7 -> 52.7 degrees, bar 48.8), hover 274 -> 294, heels
    // 377 -> 383, swing height 447 -> 445, walks in the 10 styles with >=
    // 20 s passing every bar 151 -> 161 of 280; wide: knee 666 -> 670,
    // hover 379 -> 412, toes still 667 -> 666, contact speed 648 -> 646
    // (depressed and sexy, 2-4 s of data), float 615 -> 613, the >= 20 s
    // styles' issue bars 410 -> 413 of 420, every bar 109 -> 140. A third
    // without the fallback: 4 michael-jackson walks spiked (a moonwalk's
    // sliding toe let go fast); a third of the gap in too: default contact
    // speed 448 -> 447, wide 648 -> 645 (old at 1.4 m/s on the circle 11.5
    // -> 21.3 cm/s).
    std::vector<Vec3> shift(T);
    std::vector<double> weight(T, 0.0), held(T, 0.0), flat(T, 0.0);
    std::vector<Vec3> landing(T);           // the eased landings' horizontal corrections
    std::vector<int> land_from(seg.size());  // each lock's first blend-in frame
    std::vector<uint8_t> eased(T, 0);
    auto lock = [&](size_t i, bool short_out) {
      const int f = seg[i].first, e = seg[i].second;
      // A support the flight fill planted: a hovering foot is often turned
      // heel-down, so brought down its heel goes through the floor; its
      // ankle is raised to the style's lowest (as heels_above_floor).
      const bool fill = std::any_of(filled[side].begin() + f, filled[side].begin() + e, [](uint8_t x) { return x != 0; });
      const int gap_before = i > 0 ? f - seg[i - 1].second : T, gap_after = i + 1 < seg.size() ? seg[i + 1].first - e : T;
      const int rin = std::min(opt.blend_frames, gap_before / 2), rout = std::min(opt.blend_frames, short_out ? gap_after / 3 : gap_after / 2);
      Vec3 anchor;
      for (int k = f; k < e; ++k) anchor = anchor + P(k, toe);
      anchor = anchor * (1.0 / (e - f));
      for (int k = std::max(0, f - rin); k < std::min(T, e + rout); ++k) {
        double x = k < f ? 1.0 - double(f - k) / (rin + 1) : k >= e ? 1.0 - double(k - e + 1) / (rout + 1) : 1.0;
        weight[k] = x * x * (3 - 2 * x);
        flat[k] = fill ? weight[k] : 0.0;
        // The toe keeps the network's own small motion about the anchor (a
        // foot rolls and pivots: real toes move 1-15 cm/s while down), softly
        // bounded to lock_residual: o' = o r / sqrt(r^2 + |o|^2). Its height
        // above the floor the same way, to kHeightResidual of it, where it
        // is still (the network holds planted toes up to the contact height),
        // fading out as it speeds up to lift off: pulling a lifting toe down
        // straightens the knee that swings it. But while the other foot is
        // off the floor this toe is the support and is held down whatever
        // its speed, up to its contact's last kSupportTail frames (walking
        // always has a foot down: see kSupportTail).
        Vec3 o = P(k, toe) - anchor;
        o.y = 0;
        auto keep = [](double len, double r) { return r > 0 ? r / std::sqrt(r * r + len * len) : 0.0; };
        shift[k] = o * (keep(norm(o), opt.lock_residual) - 1);
        const double h = std::max(0.0, P(k, toe).y);
        const bool support = !other[k] && k >= f && k < e - kSupportTail;
        const double still = support ? 1.0 : 1.0 - std::clamp((speed[k] - kToeStillSpeed) / (kLiftSpeed - kToeStillSpeed), 0.0, 1.0);
        shift[k].y = h * (keep(h, kHeightResidual * opt.lock_residual) - 1) * still * still * (3 - 2 * still);
      }
      // The eased landing (below): the correction C and its change per
      // frame V at the contact's first frame, reached from none along the
      // blend-in frames by a cubic Hermite.
      const Vec3 C{shift[f].x, 0, shift[f].z}, V = f + 1 < e ? Vec3{shift[f + 1].x - shift[f].x, 0, shift[f + 1].z - shift[f].z} : Vec3{};
      land_from[i] = std::max(0, f - rin);
      for (int k = land_from[i]; k < f; ++k) {
        const double x = double(k - (f - rin - 1)) / (rin + 1);
        landing[k] = C * (x * x * (3 - 2 * x)) + V * (x * x * (x - 1) * (rin + 1));
      }
    };
    for (size_t i = 0; i < seg.size(); ++i) {
      lock(i, true);
      for (int k = seg[i].first; k < seg[i].second - kSupportTail; ++k) held[k] = !other[k];
    }
    // Where a support toe is still above its lock's height with the knee
    // straight (the network stretches a fast walk's stance leg past its
    // bones' length: not-confident at 1.8 m/s, hip to ankle 83.7 cm against
    // 80.1, so the rigid leg held its toe 3-7 cm up, its heel on the floor),
    // the foot turns down about the ankle to that height (lower_toe), the
    // leg then moved by the toe's horizontal change so the toe stays where
    // the lock put it (twice: the move can lift it again). Faded in and
    // out over a generated frame (triangle_smooth) around the support
    // frames. mg eval, wide model: toe float bar 574 -> 615 of 672 walks,
    // toe hover 354 -> 379, toes still 661 -> 667, heels 421 -> 426, the 15
    // styles with >= 20 s: the bars 402 -> 410 of 420 walks, every
    // bar 98 -> 109; default model: hover 270 -> 274, heels 378 -> 377, sad
    // at 1.8 m/s on the circle's knee range 48.86 -> 48.66 degrees (bar
    // 48.85). Turned at every lock frame: float 620 but contact speed 648
    // -> 643 and knee 666 -> 661; without the leg move: float 610, contact
    // speed 647; the whole body lowered to the lower toe instead (no
    // erosion in ground_body): float 613 but knee 666 -> 640, swing height
    // 620 -> 588.
    held = triangle_smooth(held, w->fps);
    auto apply = [&](int f) {
      Vec3 d = shift[f] * weight[f];
      if (eased[f]) d.x = landing[f].x, d.z = landing[f].z;
      const double y = P(f, toe).y;
      d.y = std::max(y + d.y, 0.0) - y;  // and never below the floor
      if (norm(d) >= 1e-9) leg_move(gj, side, &P(f, 0), d);
      for (int it = 0; it < 2 && held[f] > 0; ++it) {
        const Vec3 t0 = P(f, toe);
        lower_toe(gj, side, &P(f, 0), t0.y - held[f] * (t0.y - y - d.y));
        Vec3 back = t0 - P(f, toe);
        back.y = 0;
        if (norm(back) < 1e-6) break;
        leg_move(gj, side, &P(f, 0), back);
      }
      if (flat[f] > 0) heel_up(gj, side, &P(f, 0), flat[f] * (w->ankle_floor - P(f, gj.ankle[side]).y));
    };
    LegFrames before(gj, side, w->positions.data(), J);
    before.save(0, T);
    for (int f = 0; f < T; ++f) apply(f);
    for (size_t i = 0; i < seg.size(); ++i) {  // a blend-out that jerks the leg takes the longer one
      const int e = seg[i].second, gap_after = i + 1 < seg.size() ? seg[i + 1].first - e : T;
      const int b = std::min(T, e + std::min(opt.blend_frames, gap_after / 2));
      if (peak_accel(w->positions.data(), J, w->fps, std::max(e - 2, 0), std::min(b + 1, T - 1), {gj.knee[side], gj.ankle[side], toe}) <= kLiftAccel) continue;
      before.restore(e, b);
      lock(i, false);
      for (int f = e; f < b; ++f) apply(f);
    }
    // A blend-in pulls the still swinging toe onto its anchor before the
    // contact, and a leg reaching for it snaps straight (angry at 1.9 m/s:
    // knees at 40-47 m/s^2 at 15 fps mid-swing, the network's 10-15, and
    // the toe lifted 2-3 cm where the IK fell short). A blend-in that
    // accelerates the leg past kLandAccel eases the toe's horizontal
    // correction in along the swing's own approach instead (the Hermite in
    // lock), kept where that is calmer, under kLiftAccel, and the toe meets
    // the contact no faster than it did or than kLiftSpeed. mg eval,
    // default model: walks whose 30 fps acceleration p99 is above 51 m/s^2
    // 9 -> 7 of 448 (median p99 30.3 -> 30.0), bar 18 423 -> 429, heels 384
    // -> 396, hover 294 -> 297, but strides 429 -> 428, scuff 447 -> 446,
    // swing height 445 -> 444; wide: heels 426 -> 445, strides 574 -> 578,
    // hover 410 -> 412, float 632 -> 631, swing height 623 -> 622. Meeting
    // the contact at any speed: 6 walks above 51 but contact speed 448 ->
    // 444 and scuff 447 -> 443 (fast walks' toes slid in); at no more than
    // before: hardly a landing eased (9 walks). The blend-in moved by the
    // contact's first offset alone (no Hermite, no guard): contact speed
    // 395, spike-free 417 (toes reached the floor sliding).
    for (size_t i = 0; i < seg.size(); ++i) {
      const int f = seg[i].first, a = land_from[i], lo = std::max(a - 2, 0), hi = std::min(f + 1, T - 1);
      if (a >= f) continue;
      auto peak = [&] { return peak_accel(w->positions.data(), J, w->fps, lo, hi, {gj.knee[side], gj.ankle[side], toe}); };
      auto arrival = [&] {  // the toe's speed at the contact's first frame
        const Vec3 d = P(std::min(f + 1, T - 1), toe) - P(std::max(f - 1, 0), toe);
        return std::hypot(d.x, d.z) * w->fps / 2;
      };
      const double pulled = peak();
      if (pulled <= kLandAccel) continue;
      const double arrived = std::max(arrival(), kLiftSpeed);
      LegFrames kept(gj, side, w->positions.data(), J);
      kept.save(a, f);
      before.restore(a, f);
      for (int k = a; k < f; ++k) eased[k] = 1, apply(k);
      const double calmer = peak();
      if (calmer < pulled && calmer <= kLiftAccel && arrival() <= arrived) continue;
      kept.restore();
      for (int k = a; k < f; ++k) eased[k] = 0;
    }
    bend_swing_knees(gj, side, planted[side], planted[1 - side], w->positions.data(), T, J, w->fps, knee_gain);
    steep_toes(gj, side, w->positions.data(), T, J, w->fps);
    flat_tiptoes(gj, side, w->positions.data(), T, J, w->fps);
    const double raise = swing_raise(gj, side, planted[side], w->positions.data(), T, J, w->fps, opt.gait.gait.swing_height);
    swing_clearance(gj, side, planted[side], w->positions.data(), T, J, w->fps, w->swing_clear, raise);  // planted: the contacts' frames
    for (size_t i = 0; i + 1 < seg.size(); ++i) retime_swing(gj, side, w->positions.data(), J, w->fps, seg[i].second - 1, seg[i + 1].first);
  }
  unflip_knees(gj, w->positions.data(), T, J, w->fps);
  ease_arms(s, w->positions.data(), T, J, w->fps);
}

}  // namespace mg
