// `node scripts/take-variants.mjs IN.trc OUT.trc [options]`: a take made to look like another lab's, to
// try the setup and the fit on what the shared files do not have (docs/inversion.md, "Other labs'
// takes"). Options, applied in this order: --band N (N markers on a headband riding the head, mounted
// on the frame of markers --mount A,B,C, default 0,1,2: the band rides their rigid motion; --band-noise
// MM of Gaussian noise on its coordinates), --noise MM
// (Gaussian noise on every coordinate), --motion X (heavy head motion ×X: a 15° nod at 0.31 Hz, a 20°
// turn at 0.17 Hz and a 30 × 20 mm sway, about a pivot 12 cm below and 6 cm behind the mount),
// --rate HZ (resampled by linear interpolation), --gaps N (N gaps of 2–15 frames per marker),
// --spikes N (N two-frame spikes of ~17 mm on random markers), --long-gaps (markers 28 and 22 lost for
// 3 and 5 s, marker 35 for the last 20 %), --mirror (x → −x), --scale X, --z-up ((x, y, z) →
// (x, −z, y)), --keep I,J,… (only these markers). Markers are renamed M01…; seeded, so a variant is
// the same file every time. Needs only Node.
import { readFileSync, writeFileSync } from 'node:fs';

const [input, output, ...rest] = process.argv.slice(2);
if (!input || !output) {
  console.error('usage: node scripts/take-variants.mjs IN.trc OUT.trc [--band N] [--motion X] …');
  process.exit(2);
}
const opt = {};
for (let i = 0; i < rest.length; i++) {
  const key = rest[i].replace(/^--/, '');
  const flag = ['long-gaps', 'mirror', 'z-up'].includes(key);
  opt[key] = flag ? true : rest[++i];
}

// a seeded generator (mulberry32) and its normal deviates (Box–Muller)
let seed = 3;
const rand = () => {
  seed = (seed + 0x6d2b79f5) | 0;
  let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
  t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
  return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
};
const normal = () => Math.sqrt(-2 * Math.log(1 - rand())) * Math.cos(2 * Math.PI * rand());

const lines = readFileSync(input, 'utf8').split('\n');
let rate = Number(lines[2].split('\t')[0]);
const names = lines[3]
  .split('\t')
  .slice(2)
  .filter((c) => c.trim() !== '');
let X = lines
  .slice(5)
  .filter((l) => /^\d/.test(l))
  .map((l) => {
    const v = l.split('\t').slice(2, 2 + 3 * names.length);
    return names.map((_, k) => [0, 1, 2].map((a) => (v[3 * k + a] === '' ? NaN : Number(v[3 * k + a]))));
  });

const sub = (a, b) => a.map((v, i) => v - b[i]);
const add = (a, b) => a.map((v, i) => v + b[i]);
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => a.map((v) => v / Math.hypot(...a));
// an orthonormal frame on three points: origin, axes (rows)
const frameOf = ([p, q, r]) => {
  const e1 = unit(sub(q, p));
  const e3 = unit(cross(e1, sub(r, p)));
  return { o: p, axes: [e1, cross(e3, e1), e3] };
};
const toLocal = (f, x) => f.axes.map((e) => dot(e, sub(x, f.o)));
const toLab = (f, l) =>
  add(
    f.o,
    [0, 1, 2].map((i) => l[0] * f.axes[0][i] + l[1] * f.axes[1][i] + l[2] * f.axes[2][i]),
  );

const mount = (opt.mount ?? '0,1,2').split(',').map(Number);
const centre = [0, 1, 2].map((a) => mount.reduce((s, k) => s + X[0][k][a], 0) / mount.length);
if (opt.band) {
  const n = Number(opt.band);
  const f0 = frameOf(mount.map((k) => X[0][k]));
  const band = Array.from({ length: n }, (_, i) => {
    const a = 0.3 + (2 * Math.PI * i) / n;
    return toLocal(f0, add(centre, [95 * Math.cos(a), 60 + 8 * Math.sin(3 * a), -70 + 85 * Math.sin(a)]));
  });
  const jitter = () => Number(opt['band-noise'] ?? 0) * normal();
  X = X.map((row) => [
    ...row,
    ...band.map((b) => toLab(frameOf(mount.map((k) => row[k])), b).map((v) => v + jitter())),
  ]);
}
if (opt.noise) X = X.map((row) => row.map((p) => p.map((v) => v + Number(opt.noise) * normal())));
if (opt.motion) {
  const x = Number(opt.motion);
  const pivot = add(centre, [0, -120, -60]);
  X = X.map((row, f) => {
    const t = f / rate;
    const a = x * ((15 * Math.PI) / 180) * Math.sin(2 * Math.PI * 0.31 * t);
    const b = x * ((20 * Math.PI) / 180) * Math.sin(2 * Math.PI * 0.17 * t + 1);
    const sway = [x * 30 * Math.sin(2 * Math.PI * 0.11 * t), 0, x * 20 * Math.sin(2 * Math.PI * 0.23 * t)];
    return row.map((p) => {
      const [u, v, w] = sub(p, pivot);
      const [v1, w1] = [Math.cos(a) * v - Math.sin(a) * w, Math.sin(a) * v + Math.cos(a) * w]; // nod about x
      const [u2, w2] = [Math.cos(b) * u + Math.sin(b) * w1, -Math.sin(b) * u + Math.cos(b) * w1]; // turn about y
      return add(add([u2, v1, w2], pivot), sway);
    });
  });
}
if (opt.rate) {
  const out = Number(opt.rate);
  const n = Math.floor(((X.length - 1) / rate) * out) + 1;
  X = Array.from({ length: n }, (_, i) => {
    const s = (i / out) * rate;
    const [f, w] = [Math.min(Math.floor(s), X.length - 2), s - Math.min(Math.floor(s), X.length - 2)];
    return X[f].map((p, k) => p.map((v, a) => v * (1 - w) + X[f + 1][k][a] * w));
  });
  rate = out;
}
const markers = X[0].length;
const lose = (k, from, to) => {
  for (let f = Math.max(0, from); f < Math.min(X.length, to); f++) X[f][k] = [NaN, NaN, NaN];
};
for (let k = 0; k < markers && opt.gaps; k++) {
  for (let g = 0; g < Number(opt.gaps); g++) {
    const s = Math.floor(rand() * (X.length - 20));
    lose(k, s, s + 2 + Math.floor(rand() * 13));
  }
}
for (let i = 0; i < Number(opt.spikes ?? 0); i++) {
  const [f, k] = [5 + Math.floor(rand() * (X.length - 10)), Math.floor(rand() * markers)];
  const jump = [10 * normal(), 10 * normal(), 10 * normal()];
  for (const g of [f, f + 1]) X[g][k] = add(X[g][k], jump);
}
if (opt['long-gaps']) {
  lose(28, 4 * rate, 7 * rate);
  lose(22, 0, 5 * rate);
  lose(35, Math.floor(0.8 * X.length), X.length);
}
if (opt.mirror) X = X.map((row) => row.map(([x, y, z]) => [-x, y, z]));
if (opt.scale) X = X.map((row) => row.map((p) => p.map((v) => v * Number(opt.scale))));
if (opt['z-up']) X = X.map((row) => row.map(([x, y, z]) => [x, -z, y]));
const keep = opt.keep ? opt.keep.split(',').map(Number) : [...Array(markers).keys()];
const label = keep.map((k) => `M${String(k + 1).padStart(2, '0')}`);
const head = [
  `PathFileType\t4\t(X/Y/Z)\t${output}`,
  'DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames',
  `${rate}\t${rate}\t${X.length}\t${keep.length}\tmm\t${rate}\t1\t${X.length}`,
  `Frame#\tTime\t${label.join('\t\t\t')}`,
  `\t\t${label.map((_, i) => `X${i + 1}\tY${i + 1}\tZ${i + 1}`).join('\t')}`,
  '',
];
const body = X.map(
  (row, f) =>
    `${f + 1}\t${(f / rate).toFixed(6)}\t` +
    keep.map((k) => row[k].map((v) => (Number.isFinite(v) ? v.toFixed(4) : '')).join('\t')).join('\t'),
);
writeFileSync(output, [...head, ...body, ''].join('\n'));
