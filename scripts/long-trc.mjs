// The benchmarks' and tests' long recording: JawMoCap.trc played forward and backward until `frames`
// frames (60 Hz), as TRC text with its header's frame counts set. Used by scripts/bench.mjs (the
// native segmented inversion), scripts/bench-browser.mjs (the browser's memory and speed) and the e2e
// test. With `foreign`, it looks like another lab's take: the markers renamed M01…M41, the lab's up
// axis Z instead of Y, and the whole take turned 25° about that axis and moved (1.2, −0.4, 0.9) m; with
// `moving` as well, the head sways on top of that (±10° about the vertical, ±20–40 mm, periods of 3–5 s)
// and the take starts at its widest mouth opening (frame 0 is not a rest posture).
import { readFileSync } from 'node:fs';

export function longTrc(shared, frames, { foreign = false, moving = false } = {}) {
  const text = readFileSync(`${shared}/data/animface/JawMoCap.trc`, 'utf8');
  const lines = text.split('\n');
  const rows = lines.slice(5).filter((l) => l.trim() !== '' && /^\d/.test(l));
  const out = lines.slice(0, 5);
  const hdr = out[2].split('\t');
  hdr[2] = String(frames);
  hdr[7] = String(frames);
  out[2] = hdr.join('\t');
  if (foreign) {
    let m = 0;
    out[3] = out[3]
      .split('\t')
      .map((c, i) => (i >= 2 && c.trim() !== '' ? `M${String(++m).padStart(2, '0')}` : c))
      .join('\t');
  }
  out.push('');
  const move = (x, y, z, f) => {
    // Y up → Z up: (x, y, z) → (x, −z, y), then turned about Z and moved (mm)
    const sway = moving ? Math.sin((2 * Math.PI * f) / 180) : 0;
    const a = ((25 + 10 * sway) * Math.PI) / 180;
    const [c, s] = [Math.cos(a), Math.sin(a)];
    const t = moving
      ? [
          40 * Math.sin((2 * Math.PI * f) / 240),
          30 * Math.cos((2 * Math.PI * f) / 300),
          20 * Math.sin((2 * Math.PI * f) / 200),
        ]
      : [0, 0, 0];
    const [u, v, w] = [x, -z, y];
    return [c * u - s * v + 1200 + t[0], s * u + c * v - 400 + t[1], w + 900 + t[2]];
  };
  let k = 0;
  if (moving) {
    // start at the widest opening: the row where the markers named Mouth_Up and Mouth_Down are farthest apart
    const names = lines[3].split('\t');
    const col = (n) => names.indexOf(n);
    const [up, down] = [col('Mouth_Up'), col('Mouth_Down')];
    let best = -1;
    rows.forEach((r, i) => {
      const c = r.split('\t').map(Number);
      const d = Math.hypot(c[up] - c[down], c[up + 1] - c[down + 1], c[up + 2] - c[down + 2]);
      if (d > best) [best, k] = [d, i];
    });
  }
  let dir = 1;
  for (let f = 0; f < frames; f++) {
    const cells = rows[k].split('\t');
    cells[0] = String(f + 1);
    cells[1] = (f / 60).toFixed(5);
    if (foreign) {
      for (let j = 2; j + 2 < cells.length; j += 3) {
        if ([cells[j], cells[j + 1], cells[j + 2]].some((t) => t.trim() === '')) continue; // a gap stays a gap
        const p = move(Number(cells[j]), Number(cells[j + 1]), Number(cells[j + 2]), f);
        [cells[j], cells[j + 1], cells[j + 2]] = p.map((v) => v.toFixed(5));
      }
    }
    out.push(cells.join('\t'));
    if (k + dir < 0 || k + dir >= rows.length) dir = -dir;
    k += dir;
  }
  return out.join('\n') + '\n';
}
