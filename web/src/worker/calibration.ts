// The core worker's side of a calibration: what it keeps to have the recording prepared again the same
// way in a calibration worker (calibrate.worker.ts), the worker's life, and the profile applied to the
// user's engine when the fit ends. Anything upstream changing (a new file, a new preparation, other
// correspondences, another model) ends a running calibration.
import type { Engine } from '../core-pkg/facedyn_core.js';
import type { CalibrateEvent, CalibrateRequest, Event, InvertOptions } from './protocol';

type Post = (e: Event) => void;

export class Calibration {
  /** how the recording was imported; its bytes come with the request to calibrate (the page holds
   * them: a copy kept here for a calibration that may never come was 37 MB for a 10-minute TRC) */
  private source: { format: string; rateHz: number } | null = null;
  private prep: { optionsJson: string; testSplit: number } | null = null;
  private corr: string | null = null;
  private worker: Worker | null = null;
  private t0 = 0;

  constructor(
    private readonly engine: () => Engine | null,
    private readonly post: Post,
    /** the profile changed (applied or removed): the engine's inversion is gone */
    private readonly changed: () => void,
  ) {}

  /** A recording was imported; a profile belongs to the talker and the preparation it was fitted on,
   * so it goes. */
  imported(format: string, rateHz: number) {
    this.upstreamChanged();
    this.source = { format, rateHz };
    this.prep = null;
    this.corr = null;
  }
  /** The recording was prepared (null: targets that are not a recording, e.g. the demo). */
  prepared(optionsJson: string | null, testSplit: number) {
    this.upstreamChanged();
    this.prep = optionsJson === null ? null : { optionsJson, testSplit };
    this.corr = null;
  }
  /** The user set the correspondences. */
  correspondences(json: string) {
    this.upstreamChanged();
    this.corr = json;
  }
  /** The engine was rebuilt: nothing of the old one's recording stays. */
  reset() {
    this.stop();
    this.source = null;
    this.prep = null;
    this.corr = null;
  }

  /** Starts a calibration of the prepared recording (`bytes`: the file imported, as the page holds it)
   * with these inversion options. */
  start(options: InvertOptions, calibrateJson: string, bytes: ArrayBuffer) {
    try {
      this.spawn(options, calibrateJson, bytes);
    } catch (err) {
      this.post({ type: 'calibrated', resultJson: null, ended: 'failed', elapsedMs: 0 });
      throw err;
    }
  }

  private spawn(options: InvertOptions, calibrateJson: string, bytes: ArrayBuffer) {
    const engine = this.engine();
    if (!engine) throw new Error('the model is not ready yet');
    if (!this.source || !this.prep)
      throw new Error('prepare a recording first (the demo has no talker to calibrate to)');
    if (this.worker) throw new Error('a calibration is already running');
    const req: CalibrateRequest = {
      configJson: engine.baseConfigJson(),
      bytes,
      format: this.source.format,
      rateHz: this.source.rateHz,
      prepareJson: this.prep.optionsJson,
      testSplit: this.prep.testSplit,
      correspondencesJson: this.corr,
      optionsJson: JSON.stringify(options),
      calibrateJson,
    };
    const w = new Worker(new URL('./calibrate.worker.ts', import.meta.url), { type: 'module' });
    this.worker = w;
    this.t0 = performance.now();
    w.onmessage = (ev: MessageEvent<CalibrateEvent>) => this.message(w, ev.data);
    w.onerror = (ev) => {
      ev.preventDefault();
      this.failed(w, ev.message || 'the calibration worker failed');
    };
    w.postMessage(req, [req.bytes]);
    // the fit starts from the default face: a profile applied before goes now (the page cleared it)
    this.dropProfile();
    this.changed();
  }

  /** Ends a running calibration: the face keeps the default face's physics. */
  cancel() {
    if (!this.worker) return;
    this.stop();
    this.post({ type: 'calibrated', resultJson: null, ended: 'cancelled', elapsedMs: performance.now() - this.t0 });
  }

  /** Applies a profile fitted before (a restored session's); on error nothing changes. */
  apply(profileJson: string) {
    this.stop();
    this.engine()?.setProfileJson(profileJson);
    this.changed();
  }

  /** Back to the default face's physics. */
  clear() {
    this.stop();
    this.engine()?.setProfileJson('');
    this.changed();
    this.post({ type: 'calibrated', resultJson: null, ended: 'cleared', elapsedMs: 0 });
  }

  private message(w: Worker, m: CalibrateEvent) {
    if (w !== this.worker) return;
    const elapsedMs = performance.now() - this.t0;
    if (m.type === 'progress') {
      this.post({ type: 'calibrationProgress', stage: m.stage, fraction: m.fraction, elapsedMs });
      return;
    }
    if (m.type === 'error') return this.failed(w, m.message);
    this.stop();
    const engine = this.engine();
    if (!engine) return;
    const result = JSON.parse(m.json) as { profile: unknown };
    engine.setProfileJson(JSON.stringify(result.profile));
    this.changed();
    this.post({ type: 'calibrated', resultJson: m.json, ended: 'done', elapsedMs });
  }

  private failed(w: Worker, message: string) {
    if (w !== this.worker) return;
    this.stop();
    this.post({ type: 'error', where: 'calibrate', message });
    this.post({ type: 'calibrated', resultJson: null, ended: 'failed', elapsedMs: performance.now() - this.t0 });
  }

  /** What the calibration was fitted on changed: a running one ends and an applied profile goes. */
  private upstreamChanged() {
    this.stop();
    this.dropProfile();
  }

  /** Removes an applied profile before the engine's targets change (no event: the page clears its
   * calibration with what it changed). */
  private dropProfile() {
    const e = this.engine();
    if (e && e.profileJson() !== '') e.setProfileJson('');
  }

  private stop() {
    this.worker?.terminate();
    this.worker = null;
  }
}
