// Stimulus links: the solved command series, jaw, head motion, rate, model id and version, the face,
// manipulations and view settings — not the marker data — quantised, delta + varint coded, deflated and
// put in the URL hash as `#s=1.<base64url>`. Opening the link replays the animation exactly: the
// forward simulation is deterministic, and the page plays the quantised commands once it has made one.
//
// The format is the core's (core-rs/src/link/, one implementation for the page, the CLI's batch and
// Python): the page asks its worker to make or read a link; the worker answers with the core's
// stimulus or its message.
import type { CoreClient } from '../worker/client';
import { LinkError, type Stimulus } from '../worker/protocol';

export { LinkError, type Stimulus };
/** The model a link replays on (the core's `link::MODEL_ID`). */
export const MODEL_ID = 'facedyn-default-face';

type Asker = Pick<CoreClient, 'request'>;

/** The link's hash (`s=1.…`, without `#`) and the stimulus quantised as the link holds it; throws
 * LinkError with the core's message when no link can be made of it (too long, a bad value). */
export async function makeLink(client: Asker, s: Stimulus): Promise<{ hash: string; stimulus: Stimulus }> {
  const e = await client.request({ type: 'encodeLink', id: 0, stimulus: s }, 'link');
  if (e.error !== null || !e.stimulus) throw new LinkError(e.error ?? 'no stimulus');
  return { hash: e.hash, stimulus: e.stimulus };
}

/** The stimulus of a link's hash (with or without `#`) for the worker's model; throws LinkError saying
 * what is wrong with the link. */
export async function readLink(client: Asker, hash: string): Promise<Stimulus> {
  const e = await client.request({ type: 'decodeLink', id: 0, hash }, 'link');
  if (e.error !== null || !e.stimulus) throw new LinkError(e.error ?? 'no stimulus');
  return e.stimulus;
}
