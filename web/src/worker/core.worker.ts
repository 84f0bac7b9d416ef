// The core worker: owns the wasm Engine, steps the simulation at the data rate while running, and
// streams positions back in transferred buffers (a small pool handed back by the main thread).
import init, { Engine } from '../core-pkg/facedyn_core.js';
import { PROTOCOL_VERSION, allFinite, type Event, type ModelInfo, type Request } from './protocol';

let engine: Engine | null = null;
let info: ModelInfo | null = null;
let commands = new Float64Array(7);
let jawRad = 0; // the jaw target set by the UI
let jawNow = 0; // the jaw the simulation is given, slewed toward the target
/** The UI's jaw slider is slewed at 180°/s: a slider jump is not a physiological jaw movement, and the
 * model refuses rotations faster than its jaw.max_speed_deg_per_s (240°/s by default). */
const JAW_SLEW_RAD_PER_S = (180 * Math.PI) / 180;
let running = true;
const pool: { positions: Float32Array; muscleLines: Float32Array }[] = [];
let timer: ReturnType<typeof setInterval> | null = null;

function post(e: Event, transfer: Transferable[] = []) {
  (self as unknown as Worker).postMessage(e, transfer);
}

function fail(where: string, err: unknown) {
  post({ type: 'error', where, message: err instanceof Error ? err.message : String(err) });
}

function tick() {
  if (!engine || !info || !running) return;
  const buf = pool.pop();
  if (!buf) return; // the main thread still holds every buffer: skip a display frame, not a sim frame
  const t0 = performance.now();
  try {
    const maxStep = JAW_SLEW_RAD_PER_S / info.frame_rate_hz;
    jawNow += Math.max(-maxStep, Math.min(maxStep, jawRad - jawNow));
    engine.stepFrame(commands, jawNow);
  } catch (err) {
    pool.push(buf);
    running = false;
    fail('simulation', err);
    return;
  }
  const ms = performance.now() - t0;
  engine.writePositions(buf.positions);
  engine.writeMuscleLines(buf.muscleLines);
  if (!allFinite(buf.positions)) {
    pool.push(buf);
    running = false;
    fail('simulation', new Error('non-finite positions'));
    return;
  }
  post(
    {
      type: 'frame',
      frame: engine.frame(),
      positions: buf.positions,
      muscleLines: buf.muscleLines,
      activations: new Float64Array(engine.activations()),
      jawDeg: (engine.jawAngle() * 180) / Math.PI,
      msPerFrame: ms,
    },
    [buf.positions.buffer, buf.muscleLines.buffer],
  );
}

self.onmessage = async (ev: MessageEvent<Request>) => {
  const msg = ev.data;
  if (!msg || msg.v !== PROTOCOL_VERSION) {
    fail('protocol', new Error(`unsupported message ${JSON.stringify(msg?.type)}`));
    return;
  }
  try {
    switch (msg.type) {
      case 'init': {
        await init();
        const next = new Engine(msg.configJson);
        engine?.free();
        engine = next;
        info = JSON.parse(engine.infoJson()) as ModelInfo;
        const n = engine.vertexCount() * 3;
        const m = engine.muscleSegmentCount() * 6;
        pool.length = 0;
        for (let k = 0; k < 3; k++) pool.push({ positions: new Float32Array(n), muscleLines: new Float32Array(m) });
        post({ type: 'ready', info, triangles: new Uint32Array(engine.triangleIndices()), segmentOwners: new Uint32Array(engine.muscleSegmentOwners()) });
        if (timer) clearInterval(timer);
        timer = setInterval(tick, 1000 / info.frame_rate_hz);
        break;
      }
      case 'setCommands':
        commands = Float64Array.from(msg.commands);
        jawRad = (msg.jawDeg * Math.PI) / 180;
        break;
      case 'reset':
        engine?.reset();
        commands = new Float64Array(7);
        jawRad = 0;
        jawNow = 0;
        break;
      case 'run':
        running = msg.running;
        break;
      case 'returnBuffer':
        pool.push({ positions: msg.positions, muscleLines: msg.muscleLines });
        break;
    }
  } catch (err) {
    fail(msg.type, err);
  }
};
