// A calibration worker (see CalibrateRequest in protocol.ts): prepares the core worker's recording the
// same way on an engine of its own, fits the talker's profile to its training part and posts it. The
// fit is one synchronous call (seconds to a minute); Cancel ends the worker.
import init, { Engine } from '../core-pkg/facedyn_core.js';
import { exposeWasmMemory } from './wasm-memory';
import type { CalibrateEvent, CalibrateRequest } from './protocol';

function post(e: CalibrateEvent) {
  (self as unknown as Worker).postMessage(e);
}

async function calibrate(m: CalibrateRequest) {
  exposeWasmMemory((await init()).memory);
  const e = new Engine(m.configJson);
  try {
    e.importFile(new Uint8Array(m.bytes), m.format, m.rateHz);
    e.setTestSplit(m.testSplit);
    e.prepare(m.prepareJson);
    if (m.correspondencesJson) e.setCorrespondences(m.correspondencesJson);
    const json = e.calibrate(m.optionsJson, m.calibrateJson, (stage: string, fraction: number) => {
      post({ type: 'progress', stage, fraction });
      return true;
    });
    post({ type: 'done', json });
  } finally {
    e.free();
  }
}

self.onmessage = (ev: MessageEvent<CalibrateRequest>) => {
  calibrate(ev.data).catch((err) => post({ type: 'error', message: err instanceof Error ? err.message : String(err) }));
};
