// Time-series plots (uPlot: small, fast, made for this). A click on a plot seeks to that frame. A run
// longer than the plot is wide is drawn as each pixel column's range (envelope.ts).
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { envelope, type Points, type Series } from './envelope';

const PAPER_COLORS = ['#4fd1ff', '#ff9f43', '#ff6b6b', '#a29bfe', '#55efc4', '#ffeaa7', '#fd79a8'];

/** One colour per control: the paper's seven as before, then evenly spaced hues for the rest. */
export function controlColors(n: number): string[] {
  return Array.from(
    { length: n },
    (_, k) => PAPER_COLORS[k] ?? `hsl(${Math.round(((k - 7) * 360) / Math.max(1, n - 7) + 15)} 70% 62%)`,
  );
}

/** A run: `frames` frames at `rateHz`, one series per name of the plot (read from its arrays, see
 * envelope.ts; a series left out is a gap). */
export interface Run {
  frames: number;
  rateHz: number;
  series: Series[];
}

/** No run: the plot is empty. */
export const NO_RUN: Run = { frames: 0, rateHz: 1, series: [] };
const GAP: Series = { values: [] };

export interface Plot {
  /** Draws the run (read at once: the plot keeps what it draws, not the run). */
  set(run: Run): void;
  mark(frame: number): void;
  destroy(): void;
}

export function createPlot(
  host: HTMLElement,
  title: string,
  names: string[],
  colors: string[],
  yLabel: string,
  onSeek?: (idx: number) => void,
): Plot {
  const width = () => Math.max(240, host.clientWidth || 400);
  /** the frame marked, the run drawn, and its points (the frame of each) */
  let current = -1;
  let last: Run = NO_RUN;
  let shown: Points = { x: [], ys: names.map(() => []), frames: [] };
  const opts: uPlot.Options = {
    title,
    width: width(),
    height: 150,
    cursor: { drag: { x: false, y: false } },
    legend: { show: true, live: false },
    scales: { x: { time: false } },
    axes: [
      { stroke: '#9aa7b3', grid: { stroke: '#2a333c' }, label: 's' },
      { stroke: '#9aa7b3', grid: { stroke: '#2a333c' }, label: yLabel, size: 50 },
    ],
    series: [
      { label: 't' },
      ...names.map((n, i) => ({ label: n, stroke: colors[i % colors.length], width: 1.5, spanGaps: false })),
    ],
    hooks: {
      draw: [
        (u: uPlot) => {
          const n = shown.frames.length;
          if (current < 0 || n === 0 || current > shown.frames[n - 1]) return;
          const x = Math.round(u.valToPos(current / last.rateHz, 'x', true));
          const ctx = u.ctx;
          ctx.save();
          ctx.strokeStyle = '#ffffff';
          ctx.lineWidth = 1;
          ctx.beginPath();
          ctx.moveTo(x, u.bbox.top);
          ctx.lineTo(x, u.bbox.top + u.bbox.height);
          ctx.stroke();
          ctx.restore();
        },
      ],
    },
  };
  const u = new uPlot(opts, [[], ...names.map(() => [])], host);
  u.over.addEventListener('click', () => {
    const i = u.cursor.idx;
    if (onSeek && i !== null && i !== undefined && i < shown.frames.length) onSeek(shown.frames[i]);
  });
  const draw = (run: Run) => {
    last = run;
    const series = names.map((_, i) => run.series[i] ?? GAP);
    shown = envelope(run.frames, run.rateHz, series, u.bbox.width / devicePixelRatio || width());
    u.setData([shown.x, ...shown.ys] as uPlot.AlignedData);
  };
  const ro = new ResizeObserver(() => {
    u.setSize({ width: width(), height: 150 });
    // a run drawn by columns is drawn again for the new width
    if (shown.frames.length < last.frames) draw(last);
  });
  ro.observe(host);
  return {
    set: draw,
    mark(frame) {
      if (frame === current) return;
      current = frame;
      u.redraw(false, false);
    },
    destroy() {
      ro.disconnect();
      u.destroy();
    },
  };
}
