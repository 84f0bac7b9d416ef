// The benchmarks' and tests' long recording: JawMoCap.trc played forward and backward until `frames`
// frames (60 Hz), as TRC text with its header's frame counts set. Used by scripts/bench.mjs (the
// native segmented inversion), scripts/bench-browser.mjs (the browser's memory and speed) and the e2e
// test. With `foreign`, it looks like another lab's take: the markers renamed M01…M41, the lab's up
// axis Z instead of Y, and the whole take turned 25° about that axis and moved (1.2, −0.4, 0.9) m.
import { readFileSync } from 'node:fs';

export function longTrc(shared, frames, { foreign = false } = {}) {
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
  const a = (25 * Math.PI) / 180;
  const [c, s] = [Math.cos(a), Math.sin(a)];
  const move = (x, y, z) => {
    // Y up → Z up: (x, y, z) → (x, −z, y), then turned about Z and moved (mm)
    const [u, v, w] = [x, -z, y];
    return [c * u - s * v + 1200, s * u + c * v - 400, w + 900];
  };
  let k = 0;
  let dir = 1;
  for (let f = 0; f < frames; f++) {
    const cells = rows[k].split('\t');
    cells[0] = String(f + 1);
    cells[1] = (f / 60).toFixed(5);
    if (foreign) {
      for (let j = 2; j + 2 < cells.length; j += 3) {
        if ([cells[j], cells[j + 1], cells[j + 2]].some((t) => t.trim() === '')) continue; // a gap stays a gap
        const p = move(Number(cells[j]), Number(cells[j + 1]), Number(cells[j + 2]));
        [cells[j], cells[j + 1], cells[j + 2]] = p.map((v) => v.toFixed(5));
      }
    }
    out.push(cells.join('\t'));
    if (k + dir < 0 || k + dir >= rows.length) dir = -dir;
    k += dir;
  }
  return out.join('\n') + '\n';
}
