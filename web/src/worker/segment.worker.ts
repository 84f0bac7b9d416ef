// A segment worker of a parallel inversion (see SegmentRequest in protocol.ts): builds an engine on the
// core worker's model config, loads its segment's targets and jaw angles with the same
// correspondences, and solves the segment (its warm-up included) in chunks of ~100 ms, posting the
// frames solved and reading Cancel between chunks; then posts the part (numbered in the recording).
import init, { Engine } from '../core-pkg/facedyn_core.js';
import { exposeWasmMemory } from './wasm-memory';
import { SNAP_EVERY, type FrameReport, type SegmentEvent, type SegmentRequest } from './protocol';

let cancelled = false;

function post(e: SegmentEvent, transfer: Transferable[] = []) {
  (self as unknown as Worker).postMessage(e, transfer);
}

async function solve(m: Extract<SegmentRequest, { type: 'solve' }>) {
  exposeWasmMemory((await init()).memory);
  const e = new Engine(m.configJson);
  const [off, start, end] = m.segment;
  try {
    e.loadTrajectory(m.targets, m.namesJson, m.rateHz);
    // the engine holds its own copy: the message's (18 MB for half of a 10-minute take) can go
    (m as { targets: Float64Array | null }).targets = null;
    e.setJawPoses(m.jaw, m.jawShift);
    e.setCorrespondences(m.correspondencesJson);
    // this engine's frames begin at the warm-up's first
    e.startSegment(m.optionsJson, 0, start - off, end - off, off);
    let solved = 0;
    // the engine's frames begin at the warm-up's first: the n-th step solves local frame n − 1
    let local = -1;
    const snapshots: { frame: number; state: Uint8Array }[] = [];
    for (;;) {
      const t0 = performance.now();
      let over = false;
      while (performance.now() - t0 < 100) {
        const r = cancelled ? 'null' : e.segmentStep();
        if (r === 'null') {
          over = true;
          break;
        }
        // a rewind solved frames from `rewound_from` on again: the snapshots after them are out of date
        const rewound = (JSON.parse(r) as FrameReport).rewound_from;
        if (rewound !== undefined) snapshots.splice(0, snapshots.length, ...snapshots.filter((s) => s.frame < rewound));
        local++;
        // the frames kept (the warm-up's are not counted)
        solved = Math.max(0, local - (start - off) + 1);
        const f = local + off;
        if (f >= start && (f + 1) % SNAP_EVERY === 0) snapshots.push({ frame: f, state: e.segmentSnapshot() });
      }
      post({ type: 'progress', solved });
      if (over) break;
      // let a Cancel in
      await new Promise((r) => setTimeout(r, 0));
    }
    const json = e.finishSegment(cancelled);
    const commands = new Float64Array(e.segmentPartCommands());
    const trail = new Float64Array(e.segmentPartTrail());
    post({ type: 'part', json, commands, trail, snapshots }, [
      commands.buffer,
      trail.buffer,
      ...snapshots.map((s) => s.state.buffer),
    ]);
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
