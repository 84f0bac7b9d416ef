// The worker client (web/src/worker/client.ts) against a fake port, without a browser or a worker:
// requests resolve with the reply of their id, a worker error for a request rejects it, events reach
// the handlers of their type, and every message carries the protocol version.
import { describe, expect, it } from 'vitest';
import { CoreClient, type Port } from '../../web/src/worker/client';
import { PROTOCOL_VERSION, type Event } from '../../web/src/worker/protocol';

function fake() {
  const sent: unknown[] = [];
  const port: Port = { postMessage: (m) => sent.push(m), onmessage: null };
  const emit = (e: unknown) => port.onmessage?.({ data: e } as MessageEvent);
  return { port, sent, emit };
}

describe('the worker client', () => {
  it('adds the protocol version to what it sends', () => {
    const f = fake();
    new CoreClient(f.port).send({ type: 'reset' });
    expect(f.sent).toEqual([{ v: PROTOCOL_VERSION, type: 'reset' }]);
  });

  it('resolves a request with the reply of its own id only', async () => {
    const f = fake();
    const c = new CoreClient(f.port);
    const a = c.request({ type: 'frameAt', frame: 5, id: 0 }, 'positionsAt');
    const b = c.request({ type: 'frameAt', frame: 9, id: 0 }, 'positionsAt');
    const [ida, idb] = f.sent.map((m) => (m as { id: number }).id);
    expect(ida).not.toBe(idb);
    expect(c.pending).toBe(2);
    f.emit({ type: 'positionsAt', id: idb, frame: 9, positions: new Float64Array([9]) });
    f.emit({ type: 'positionsAt', id: ida, frame: 5, positions: new Float64Array([5]) });
    expect((await a).frame).toBe(5);
    expect((await b).frame).toBe(9);
    expect(c.pending).toBe(0);
  });

  it('rejects a request the worker failed, with its message', async () => {
    const f = fake();
    const c = new CoreClient(f.port);
    const r = c.request({ type: 'nodeTrajectories', nodes: [1], id: 0 }, 'nodeTrajectories');
    const id = (f.sent[0] as { id: number }).id;
    f.emit({ type: 'error', where: 'nodeTrajectories', message: 'nothing to export: invert first', id });
    await expect(r).rejects.toThrow('nodeTrajectories: nothing to export: invert first');
    // a reply of the wrong type is an error too, not a wrong value
    const q = c.request({ type: 'frameAt', frame: 1, id: 0 }, 'positionsAt');
    f.emit({ type: 'nodeTrajectories', id: (f.sent[1] as { id: number }).id, data: new Float64Array(0), frames: 0 });
    await expect(q).rejects.toThrow(/answered nodeTrajectories/);
  });

  it('hands each event to the handlers of its type, until they unsubscribe', () => {
    const f = fake();
    const c = new CoreClient(f.port);
    const got: string[] = [];
    const off = c.on('stimulus', (e) => got.push(`stimulus ${e.frames}`));
    c.on('error', (e) => got.push(`error ${e.where}`));
    f.emit({ type: 'stimulus', frames: 300 } satisfies Event);
    f.emit({ type: 'error', where: 'prepare', message: 'x' } satisfies Event);
    // an error without a pending request's id goes to the handlers, not to a waiter
    f.emit({ type: 'error', where: 'frameAt', message: 'y', id: 999 } satisfies Event);
    off();
    f.emit({ type: 'stimulus', frames: 1 } satisfies Event);
    // garbage is ignored
    f.emit(null);
    f.emit({ nope: 1 });
    expect(got).toEqual(['stimulus 300', 'error prepare', 'error frameAt']);
  });
});
