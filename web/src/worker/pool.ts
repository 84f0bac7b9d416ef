// The segment workers of a parallel inversion (issue #14), as the core worker starts them: one per
// later segment of the plan, each sent the model's config, the correspondences, the options and only
// its segment's targets; their frames solved and their parts are collected here, and a failure ends
// the pool (the core worker then goes on alone). See SegmentRequest in protocol.ts and segment.worker.ts.
import type { Engine } from '../core-pkg/facedyn_core.js';
import type { SegmentEvent, SegmentRequest } from './protocol';
import { targetsF64 } from './readout';

export type Part = Extract<SegmentEvent, { type: 'part' }>;

/** What every segment worker builds its study from (`Engine.segmentSourceJson`, the options), and
 * where each segment's targets and jaw angles come from. */
export interface Source {
  configJson: string;
  namesJson: string;
  correspondencesJson: string;
  rateHz: number;
  optionsJson: string;
  /** targets of frames from … to (f64, frames × markers × 3) */
  targets(from: number, to: number): Float64Array;
  jaw: Float64Array;
  /** 2 per frame, or empty (the jaw only turns) */
  jawShift: Float64Array;
}

/** The source of a parallel run of the engine's study with these options. */
export function segmentSource(e: Engine, optionsJson: string): Source {
  const s = JSON.parse(e.segmentSourceJson()) as {
    config: unknown;
    names: string[];
    correspondences: unknown;
    rate_hz: number;
    options?: unknown;
  };
  return {
    configJson: JSON.stringify(s.config),
    namesJson: JSON.stringify(s.names),
    correspondencesJson: JSON.stringify(s.correspondences),
    rateHz: s.rate_hz,
    // as the study runs them (a solved jaw decided from the preparation, which the segment workers lack)
    optionsJson: s.options ? JSON.stringify(s.options) : optionsJson,
    targets: (from: number, to: number) => targetsF64(e, from, to),
    jaw: new Float64Array(e.jawSeries()),
    jawShift: new Float64Array(e.jawShiftSeries()),
  };
}

export class SegmentPool {
  private workers: Worker[] = [];
  /** The later segments' parts, in plan order (null until they arrive). */
  readonly parts: (Part | null)[];
  private solved: number[];
  private over = false;

  /** Starts a worker for each segment of `plan` after the first; `onFail(why)` once if one fails. */
  constructor(
    plan: [number, number, number][],
    src: Source,
    private onFail: (why: string) => void,
  ) {
    const later = plan.slice(1);
    this.parts = later.map(() => null);
    this.solved = later.map(() => 0);
    later.forEach((segment, i) => {
      const what = `segment ${i + 2} of ${plan.length}`;
      const w = new Worker(new URL('./segment.worker.ts', import.meta.url), { type: 'module' });
      w.onmessage = (ev: MessageEvent<SegmentEvent>) => {
        const m = ev.data;
        if (this.over) return;
        if (m.type === 'progress') this.solved[i] = m.solved;
        else if (m.type === 'part') {
          this.parts[i] = m;
          w.terminate();
        } else this.fail(`${what}: ${m.message}`);
      };
      w.onerror = (ev) => this.fail(`${what}: ${ev.message || 'the segment worker failed to start'}`);
      const [from, , to] = segment;
      const req: SegmentRequest = {
        type: 'solve',
        configJson: src.configJson,
        namesJson: src.namesJson,
        correspondencesJson: src.correspondencesJson,
        rateHz: src.rateHz,
        optionsJson: src.optionsJson,
        segment,
        targets: src.targets(from, to),
        jaw: src.jaw.slice(from, to),
        jawShift: src.jawShift.slice(2 * from, src.jawShift.length ? 2 * to : 0),
      };
      w.postMessage(req, [req.targets.buffer, req.jaw.buffer, req.jawShift.buffer]);
      this.workers.push(w);
    });
  }

  /** Workers in the pool (the core worker not counted). */
  get size(): number {
    return this.workers.length;
  }

  /** Frames kept so far by the segment workers. */
  get framesSolved(): number {
    return this.solved.reduce((a, b) => a + b, 0);
  }

  /** True once every later segment's part has arrived. */
  get complete(): boolean {
    return this.parts.every((p) => p !== null);
  }

  /** Ends every worker (their work is dropped). */
  stop() {
    this.over = true;
    this.workers.forEach((w) => w.terminate());
  }

  private fail(why: string) {
    if (this.over) return;
    this.stop();
    this.onFail(why);
  }
}
