// What a time-series plot draws of a long run: every frame while the frames fit in the plot's pixel
// columns, else each column's range (its least and greatest value, in the order they occur), so that
// a 10-minute recording's 36,000 frames cost the plot two points per column instead of one per frame
// and the picture is the same at the screen's resolution: every peak and trough stays.
// The values are read from the run's arrays, not through a function per value: a function called for
// each of a run's 756,000 values (21 series × 36,000 frames) boxed each one it returned, and the page's
// redraws during a long inversion made ~12 MB of garbage each.

/** One series of a run: at frame k, `values[offset + k * stride] × scale` (`null`, `undefined`, NaN
 * or an index past the array's end: a gap). */
export interface Series {
  values: ArrayLike<number | null>;
  offset?: number;
  stride?: number;
  scale?: number;
}

/** The points to plot: their times (s), each series' values (null: a gap), and the frame each point is. */
export interface Points {
  x: number[];
  ys: (number | null)[][];
  frames: number[];
}

/** `series` over `frames` frames at `rateHz`, for a plot `columns` pixels wide. */
export function envelope(frames: number, rateHz: number, series: Series[], columns: number): Points {
  const cols = Math.max(1, Math.floor(columns));
  if (frames <= 2 * cols) return everyFrame(frames, rateHz, series);
  const out: Points = { x: [], ys: series.map(() => []), frames: [] };
  for (let b = 0; b < cols; b++) {
    const from = Math.floor((b * frames) / cols);
    const to = Math.floor(((b + 1) * frames) / cols);
    // the column's two points: at its first frame and halfway through it
    const mid = from + ((to - from) >> 1);
    out.frames.push(from, mid);
    out.x.push(from / rateHz, mid / rateHz);
  }
  for (let s = 0; s < series.length; s++) pushColumns(out.ys[s], frames, cols, series[s]);
  return out;
}

function everyFrame(frames: number, rateHz: number, series: Series[]): Points {
  const x = Array.from({ length: frames }, (_, k) => k / rateHz);
  const ys = series.map((sr) => {
    const { values, offset = 0, stride = 1, scale = 1 } = sr;
    return Array.from({ length: frames }, (_, k) => {
      const v = values[offset + k * stride];
      return typeof v === 'number' && Number.isFinite(v) ? v * scale : null;
    });
  });
  return { x, ys, frames: Array.from({ length: frames }, (_, k) => k) };
}

/** Pushes each column's least and greatest value of the series, the one that comes first first; a
 * column with no finite value is a gap. */
function pushColumns(y: (number | null)[], frames: number, cols: number, sr: Series) {
  const { values, offset = 0, stride = 1, scale = 1 } = sr;
  for (let b = 0; b < cols; b++) {
    const from = Math.floor((b * frames) / cols);
    const to = Math.floor(((b + 1) * frames) / cols);
    let lo = Infinity;
    let hi = -Infinity;
    let kLo = -1;
    let kHi = -1;
    for (let k = from; k < to; k++) {
      const v = values[offset + k * stride];
      if (typeof v !== 'number' || !Number.isFinite(v)) continue;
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
    else if (kLo <= kHi) y.push(lo * scale, hi * scale);
    else y.push(hi * scale, lo * scale);
  }
}
