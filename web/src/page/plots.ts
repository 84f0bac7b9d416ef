// Time-series plots (uPlot: small, fast, made for this). A click on a plot seeks to that frame.
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';

const PAPER_COLORS = ['#4fd1ff', '#ff9f43', '#ff6b6b', '#a29bfe', '#55efc4', '#ffeaa7', '#fd79a8'];

/** One colour per control: the paper's seven as before, then evenly spaced hues for the rest. */
export function controlColors(n: number): string[] {
  return Array.from(
    { length: n },
    (_, k) => PAPER_COLORS[k] ?? `hsl(${Math.round(((k - 7) * 360) / Math.max(1, n - 7) + 15)} 70% 62%)`,
  );
}

export interface Plot {
  set(x: number[], ys: (number | null)[][]): void;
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
  let current = -1;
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
          if (current < 0 || !u.data[0] || current >= u.data[0].length) return;
          const x = Math.round(u.valToPos(u.data[0][current] as number, 'x', true));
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
    if (onSeek && i !== null && i !== undefined) onSeek(i);
  });
  const ro = new ResizeObserver(() => u.setSize({ width: width(), height: 150 }));
  ro.observe(host);
  return {
    set(x, ys) {
      u.setData([x, ...ys] as uPlot.AlignedData);
    },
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
