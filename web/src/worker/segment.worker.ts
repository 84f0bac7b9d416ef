// A segment worker of a parallel inversion (see SegmentRequest in protocol.ts): builds an engine on the
// core worker's model config, loads its segment's targets and jaw angles with the same
// correspondences, and solves the segment (its warm-up included) in chunks of ~100 ms, posting the
// frames solved and reading Cancel between chunks; then posts the part (numbered in the recording).
import init, { Engine } from '../core-pkg/facedyn_core.js';
import type { SegmentEvent, SegmentRequest } from './protocol';

let cancelled = false;

function post(e: SegmentEvent, transfer: Transferable[] = []) {
  (self as unknown as Worker).postMessage(e, transfer);
}

async function solve(m: Extract<SegmentRequest, { type: 'solve' }>) {
  await init();
  const e = new Engine(m.configJson);
  const [off, start, end] = m.segment;
  try {
    e.loadTrajectory(m.targets, m.namesJson, m.rateHz);
    e.setJawSeries(m.jaw);
    e.setCorrespondences(m.correspondencesJson);
    // this engine's frames begin at the warm-up's first
    e.startSegment(m.optionsJson, 0, start - off, end - off, off);
    let solved = 0;
    for (;;) {
      const t0 = performance.now();
      let over = false;
      while (performance.now() - t0 < 100) {
        const r = cancelled ? 'null' : e.segmentStep();
        if (r === 'null') {
          over = true;
          break;
        }
        // the frames kept (the warm-up's are not counted)
        solved = Math.max(0, (JSON.parse(r) as { frame: number }).frame - (start - off) + 1);
      }
      post({ type: 'progress', solved });
      if (over) break;
      // let a Cancel in
      await new Promise((r) => setTimeout(r, 0));
    }
    const json = e.finishSegment(cancelled);
    const commands = new Float64Array(e.segmentPartCommands());
    const trail = new Float64Array(e.segmentPartTrail());
    post({ type: 'part', json, commands, trail }, [commands.buffer, trail.buffer]);
  } finally {
    e.free();
  }
}

self.onmessage = (ev: MessageEvent<SegmentRequest>) => {
  const m = ev.data;
  if (m.type === 'cancel') {
    cancelled = true;
    return;
  }
  solve(m).catch((err) => post({ type: 'error', message: err instanceof Error ? err.message : String(err) }));
};
