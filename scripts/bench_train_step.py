#!/usr/bin/python3
"""The Python side of the training-step comparison: the same generator,
discriminator, losses and optimiser as native_train/ (model.cpp, train.cpp),
written with Debian's python3-torch (the same 1.13 as libtorch-dev), timed on
random data of the same shapes. Run through scripts/bench_train_step.sh, which
times the C++ step in the same run and prints the ratio."""
import json, sys, time
import torch
import torch.nn as nn
import torch.nn.functional as F

cfg = json.load(open(sys.argv[1] if len(sys.argv) > 1 else 'configs/default.json'))
batch = int(sys.argv[2]) if len(sys.argv) > 2 else 32
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 20
m, t = cfg['model'], cfg.get('train', {})
J, S = 21, 16
torch.set_num_threads(t.get('threads', 2))
slope = m.get('leaky_slope', 0.2); eps = m.get('norm_eps', 1e-5)
W, K, widths, up = m['style_dim'], m['kernel'], m['widths'], m['joint_up']
n = len(widths) - 1
cin = 2 if m.get('phase') else 1  # the gait-phase input channel (shared/model_config.h)

def joint_axis(level):
    h = 3
    for i in range(n, level, -1): h *= up[i - 1]
    return h

class ConvAdaIN(nn.Module):
    def __init__(s, cin, cout, kh, kw, stride, transposed=False, u=1):
        super().__init__()
        s.t = transposed; s.pad = 0 if transposed else kw // 2
        s.conv = nn.ConvTranspose2d(cin, cout, (u, 4), (u, 2), (0, 1)) if transposed else nn.Conv2d(cin, cout, (kh, kw), (1, stride), (kh // 2, 0))
        s.affine = nn.Linear(W, 2 * cout)
    def forward(s, x, w):
        if s.pad: x = F.pad(x, (s.pad, s.pad, 0, 0), mode='reflect')
        x = s.conv(x)
        mean = x.mean((2, 3), keepdim=True); var = (x - mean).pow(2).mean((2, 3), keepdim=True)
        x = (x - mean) * torch.rsqrt(var + eps)
        g, b = s.affine(w).chunk(2, 1)
        return F.leaky_relu(x * g[:, :, None, None] + b[:, :, None, None], slope)

class Gen(nn.Module):
    def __init__(s):
        super().__init__()
        s.embed = nn.Embedding(S, m['embed_dim'])
        s.fc = nn.ModuleList([nn.Linear(m['embed_dim'] + m['z_dim'] if i == 0 else W, W) for i in range(m['mlp_layers'])])
        s.enc = nn.ModuleList([ConvAdaIN(cin if i == 0 else widths[i - 1], widths[i], 3, K, 1 if i == 0 else 2) for i in range(n + 1)])
        s.up = nn.ModuleList([ConvAdaIN(widths[i], widths[i - 1], 0, 4, 2, True, up[i - 1]) for i in range(1, n + 1)])
        s.dec = nn.ModuleList([ConvAdaIN(2 * widths[i - 1], widths[i - 1], 3, K, 1) for i in range(1, n + 1)])
        s.out = nn.Conv2d(widths[0], 3 * J, (joint_axis(0), 1))
    def mapping(s, style, z):
        x = torch.cat([s.embed(style), z], 1)
        for i, f in enumerate(s.fc):
            x = f(x)
            if i + 1 < len(s.fc): x = F.leaky_relu(x, slope)
        return x
    def forward(s, feat, w):
        x = feat.view(feat.size(0), cin, 3, feat.size(2)); skips = []
        for e in s.enc: x = e(x, w); skips.append(x)
        for i in range(n, 0, -1):
            x = s.up[i - 1](x, w)
            x = torch.cat([x, skips[i - 1].repeat(1, 1, x.size(2) // 3, 1)], 1)
            x = s.dec[i - 1](x, w)
        return s.out(x).squeeze(2)

class Disc(nn.Module):
    def __init__(s, cin):
        super().__init__()
        dw = t.get('disc_widths', [64, 96, 128, 128]); layers = []; c = cin
        for w in dw: layers.append(nn.utils.spectral_norm(nn.Conv1d(c, w, 5, 2, 2))); c = w
        s.convs = nn.ModuleList(layers)
        s.head = nn.utils.spectral_norm(nn.Linear(c, 1)); s.cls = nn.utils.spectral_norm(nn.Linear(c, S))
    def forward(s, x):
        for c in s.convs: x = F.leaky_relu(c(x), 0.2)
        h = x.mean(2)
        return s.head(h).squeeze(1), s.cls(h)

# The canonical skeleton's topology, from the same file the C++ side reads.
rows = [l.split('\t') for l in open('data/skeletons/canonical.tsv') if l.strip() and not l.startswith('#')]
names = [r[0] for r in rows]
parents = [-1 if r[1] == '-' else names.index(r[1]) for r in rows]
assert len(parents) == J
child = torch.tensor(list(range(1, J))); par = torch.tensor(parents[1:]); L = torch.full((J,), 0.2)
def shape_losses(pose):
    p = pose.view(pose.size(0), J, 3, -1)
    bone = p.index_select(1, child) - p.index_select(1, par)
    ln = (bone.pow(2).sum(2) + 1e-12).sqrt()
    Lc = L.index_select(0, child).view(1, -1, 1)
    bone_pct = ((ln - Lc).abs() / Lc).mean() * 100
    hips = torch.stack([p[:, 0, 0], p[:, 0, 2]], 1)
    curve_cm = F.avg_pool1d(hips, t.get('curve_pool', 8)).abs().mean() * 100
    return curve_cm, bone_pct

g, d = Gen(), Disc(3 * J + 3 * cin)
og = torch.optim.Adam(g.parameters(), t.get('lr_g', 2e-4), betas=(0.5, 0.999))
od = torch.optim.Adam(d.parameters(), t.get('lr_d', 1e-4), betas=(0.5, 0.999))
T = m['window']
real_pose, real_feat = torch.randn(batch, 3 * J, T), torch.randn(batch, 3 * cin, T)
real_style = torch.randint(S, (batch,)); cond_feat = torch.randn(batch, 3 * cin, T)
style_fake = torch.randint(S, (batch,)); z = torch.randn(batch, m['z_dim'])

def step():
    with torch.no_grad(): fake = g(cond_feat, g.mapping(style_fake, z))
    rl, rc = d(torch.cat([real_pose, real_feat], 1)); fl, _ = d(torch.cat([fake, cond_feat], 1))
    ld = F.binary_cross_entropy_with_logits(rl, torch.full_like(rl, 0.9)) + F.binary_cross_entropy_with_logits(fl, torch.full_like(fl, 0.1)) + F.cross_entropy(rc, real_style)
    od.zero_grad(); ld.backward(); od.step()
    fake = g(cond_feat, g.mapping(style_fake, z))
    fl, fc = d(torch.cat([fake, cond_feat], 1))
    c, b = shape_losses(fake)
    lg = F.binary_cross_entropy_with_logits(fl, torch.ones_like(fl)) + 5 * F.cross_entropy(fc, style_fake) + 0.1 * c + 0.1 * b
    og.zero_grad(); lg.backward(); og.step()

times = []
for i in range(reps + 2):
    a = time.perf_counter(); step(); dt = (time.perf_counter() - a) * 1e3
    if i >= 2: times.append(dt)
times.sort()
print(f"Python (torch {torch.__version__}) training step, batch {batch}: {times[len(times) // 2]:.1f} ms (median of {reps})")
