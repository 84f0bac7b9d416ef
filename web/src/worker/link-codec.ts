// Stimulus links through the core (core-rs/src/link/: the one implementation of the format), for the
// realms that hold the wasm module: the core worker (which answers the page's encodeLink/decodeLink),
// the jsPsych example and the tests. The stimulus's fields cross as the link's own header JSON, its
// series as Float64Arrays.
import { decodeLink, encodeLink, linkSetupJson, type LinkData } from '../core-pkg/facedyn_core.js';
import { LinkError, type Event, type Face, type Msg, type MuscleSet, type Stimulus } from './protocol';

/** The core's error as a LinkError (its message says what is wrong); a panic in the core (a
 * WebAssembly.RuntimeError: a bug, never a link's fault) is thrown as it is. */
function linkError(e: unknown): LinkError {
  if (e instanceof WebAssembly.RuntimeError) throw e;
  return new LinkError(e instanceof Error ? e.message : String(e));
}

/** A stimulus's fields as the link's header has them (core-rs/src/link/mod.rs): what the core reads. */
function headerOf(s: Stimulus): string {
  return JSON.stringify({
    model: s.model,
    rate_hz: s.rateHz,
    command_scale: s.commandScale,
    view: s.view,
    manipulation: s.manipulation,
    ...(s.muscles === 'paper' ? {} : { muscles: s.muscles }),
    ...(s.face ? { face: s.face } : {}),
    ...(s.profile ? { profile: s.profile } : {}),
  });
}

/** The link's header, as the core wrote it. */
interface Header {
  model: Stimulus['model'];
  rate_hz: number;
  command_scale: number;
  view: Stimulus['view'];
  manipulation: Stimulus['manipulation'];
  muscles?: MuscleSet;
  face?: Face;
  profile?: Stimulus['profile'];
}

function stimulusOf(d: LinkData): Stimulus {
  try {
    const h = JSON.parse(d.headerJson) as Header;
    const [jawShift, head] = [d.jawShift, d.head];
    return {
      model: h.model,
      rateHz: h.rate_hz,
      muscles: h.muscles ?? 'paper',
      ...(h.face ? { face: h.face } : {}),
      ...(h.profile ? { profile: h.profile } : {}),
      commands: d.commands,
      jaw: d.jaw,
      ...(jawShift ? { jawShift } : {}),
      ...(head ? { head } : {}),
      commandScale: h.command_scale,
      view: h.view,
      manipulation: h.manipulation,
    };
  } finally {
    d.free();
  }
}

/** The link's hash (`s=1.…`, without `#`) and the stimulus quantised as the link holds it (what the page
 * plays once it has made the link: decoding the hash gives it back to the bit). */
export function encodeStimulus(s: Stimulus): { hash: string; stimulus: Stimulus } {
  let d: LinkData;
  try {
    d = encodeLink(headerOf(s), s.commands, s.jaw, s.jawShift, s.head);
  } catch (e) {
    throw linkError(e);
  }
  const hash = d.hash;
  return { hash, stimulus: stimulusOf(d) };
}

/** Decodes a hash (with or without `#`) for the model `modelVersion` at `rateHz`; throws LinkError. */
export function decodeStimulus(hash: string, expected: { modelVersion: string; rateHz: number }): Stimulus {
  let d: LinkData;
  try {
    d = decodeLink(hash, expected.modelVersion, expected.rateHz);
  } catch (e) {
    throw linkError(e);
  }
  return stimulusOf(d);
}

/** The muscle set and talker's face a link needs (built before it plays), or null when the hash is not
 * a readable link (decodeStimulus then says why). */
export function linkSetup(hash: string): { muscles: MuscleSet; face: Face | null } | null {
  return JSON.parse(linkSetupJson(hash)) as { muscles: MuscleSet; face: Face | null } | null;
}

/** The worker's answer to the page's encodeLink / decodeLink (`expected`: its engine's version and rate). */
export function linkReply(
  msg: Extract<Msg, { type: 'encodeLink' | 'decodeLink' }>,
  expected: { modelVersion: string; rateHz: number },
): Extract<Event, { type: 'link' }> {
  try {
    const { hash, stimulus } =
      msg.type === 'encodeLink'
        ? encodeStimulus(msg.stimulus)
        : { hash: msg.hash.replace(/^#/, ''), stimulus: decodeStimulus(msg.hash, expected) };
    return { type: 'link', id: msg.id, hash, stimulus, error: null };
  } catch (e) {
    return { type: 'link', id: msg.id, hash: '', stimulus: null, error: linkError(e).message };
  }
}
