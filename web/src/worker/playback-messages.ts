// The core worker's playback messages: play, seek, a stimulus loaded, the command scale, the face and
// the corrective shown, and what is read out of the playback (a frame's positions, node trajectories,
// a motion file). Each acts on the worker's engine and playback through the host it is given.
import type { Engine } from '../core-pkg/facedyn_core.js';
import type { Event, Request } from './protocol';
import type { Playback } from './playback';
import { motionFileEvent } from './readout';

/** The core worker's side of the playback. */
export interface PlaybackHost {
  engine(): Engine | null;
  pb: Playback;
  /** the worker's mode becomes playback / is it */
  toPlayback(): void;
  isPlayback(): boolean;
  /** posts the frame shown (the time it took) */
  show(frame: number, ms: number): void;
  post(e: Event, transfer?: Transferable[]): void;
  /** drops a running inversion */
  dropJob(): void;
  nc(): number;
  rateHz(): number;
}

/** Handles `msg` when it is a playback message (true), else leaves it to the worker (false); throws
 * what the worker reports as its error. */
export function playbackMessage(msg: Request, h: PlaybackHost): boolean {
  const engine = h.engine();
  switch (msg.type) {
    case 'play':
      h.pb.playing = msg.playing;
      h.pb.speed = Math.max(0.05, Math.min(4, msg.speed));
      if (!h.isPlayback() && h.pb.frames > 0) h.toPlayback();
      return true;
    case 'seek': {
      if (h.pb.frames === 0) return true;
      h.toPlayback();
      const k = Math.max(0, Math.min(h.pb.frames - 1, Math.round(msg.frame)));
      const t0 = performance.now();
      h.pb.goTo(k);
      h.show(k, performance.now() - t0);
      return true;
    }
    case 'loadStimulus': {
      if (msg.commands.length !== h.nc() * msg.jaw.length)
        throw new Error(
          `${msg.commands.length / h.nc()} command frames of ${h.nc()} controls for ${msg.jaw.length} jaw angles`,
        );
      h.dropJob();
      h.pb.scale = msg.commandScale;
      h.pb.start(msg.commands, msg.jaw, msg.jawShift);
      h.toPlayback();
      h.post({ type: 'stimulus', frames: msg.jaw.length });
      return true;
    }
    case 'setCommandScale':
      if (!Number.isFinite(msg.scale) || msg.scale < 0 || msg.scale > 3)
        throw new Error(`command scale must be between 0 and 3, got ${msg.scale}`);
      h.pb.scale = msg.scale;
      h.pb.resimulate();
      return true;
    case 'showGenericFace':
    case 'showCorrection':
      // the same commands on the default face (or back on the talker's), or with the profile's
      // corrective drawn or not: the frame shown re-simulated
      if (!engine) return true;
      if (msg.type === 'showGenericFace') engine.setShowGenericFace(msg.on);
      else engine.setCorrectionShown(msg.on);
      h.pb.resimulate();
      return true;
    case 'frameAt': {
      if (!engine || h.pb.frames === 0) throw new Error('nothing to play');
      const k = Math.max(0, Math.min(h.pb.frames - 1, msg.frame));
      h.post({ type: 'positionsAt', id: msg.id, frame: k, positions: h.pb.positionsAt(engine, k) });
      return true;
    }
    case 'nodeTrajectories': {
      if (!engine || h.pb.frames === 0) throw new Error('nothing to export: invert first');
      const out = h.pb.nodeTrajectories(engine, msg.nodes);
      h.post({ type: 'nodeTrajectories', id: msg.id, data: out, frames: h.pb.frames }, [out.buffer]);
      return true;
    }
    case 'motionFile': {
      if (!engine || h.pb.frames === 0) throw new Error('nothing to export: invert first');
      const { event, transfer } = motionFileEvent(engine, h.pb, msg, h.rateHz());
      h.post(event, transfer);
      return true;
    }
    default:
      return false;
  }
}
