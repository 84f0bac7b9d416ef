// What a time-series plot draws of a long run: every frame while the frames fit in the plot's pixel
// columns, else each column's range (its least and greatest value, in the order they occur), so that
// a 10-minute recording's 36,000 frames cost the plot two points per column instead of one per frame
// and the picture is the same at the screen's resolution: every peak and trough stays.

/** The points to plot: their times (s), each series' values (null: a gap), and the frame each point is. */
export interface Points {
  x: number[];
  ys: (number | null)[][];
  frames: number[];
}

/** `series` series over `frames` frames at `rateHz`, `value(s, k)` series s at frame k (NaN: a gap),
 * for a plot `columns` pixels wide. */
export function envelope(
  frames: number,
  rateHz: number,
  series: number,
  value: (s: number, k: number) => number,
  columns: number,
): Points {
  const cols = Math.max(1, Math.floor(columns));
  if (frames <= 2 * cols) return everyFrame(frames, rateHz, series, value);
  const out: Points = { x: [], ys: Array.from({ length: series }, () => []), frames: [] };
  for (let b = 0; b < cols; b++) {
    const from = Math.floor((b * frames) / cols);
    const to = Math.floor(((b + 1) * frames) / cols);
    // the column's two points: at its first frame and halfway through it
    const mid = from + ((to - from) >> 1);
    out.frames.push(from, mid);
    out.x.push(from / rateHz, mid / rateHz);
    for (let s = 0; s < series; s++) pushRange(out.ys[s], from, to, s, value);
  }
  return out;
}

function everyFrame(frames: number, rateHz: number, series: number, value: (s: number, k: number) => number): Points {
  const x = Array.from({ length: frames }, (_, k) => k / rateHz);
  const ys = Array.from({ length: series }, (_, s) =>
    Array.from({ length: frames }, (_, k) => {
      const v = value(s, k);
      return Number.isFinite(v) ? v : null;
    }),
  );
  return { x, ys, frames: Array.from({ length: frames }, (_, k) => k) };
}

/** Pushes the least and the greatest value of series s over frames from … to (excluded), the one
 * that comes first first; a column with no finite value is a gap. */
function pushRange(y: (number | null)[], from: number, to: number, s: number, value: (s: number, k: number) => number) {
  let lo = Infinity;
  let hi = -Infinity;
  let kLo = -1;
  let kHi = -1;
  for (let k = from; k < to; k++) {
    const v = value(s, k);
    if (!Number.isFinite(v)) continue;
    if (v < lo) {
      lo = v;
      kLo = k;
    }
    if (v > hi) {
      hi = v;
      kHi = k;
    }
  }
  if (kLo < 0) y.push(null, null);
  else if (kLo <= kHi) y.push(lo, hi);
  else y.push(hi, lo);
}
