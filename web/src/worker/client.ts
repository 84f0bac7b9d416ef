// The page's side of the worker protocol, typed: `send` (no reply), `request` (resolves with the reply
// event carrying the request's id, rejects with the worker's error for it), `on(type, handler)` for the
// event stream. Hand-written rather than Comlink: the worker's traffic is mostly a stream of events
// (frames at the data rate whose transferred buffers come back to a pool, progress, parts of a parallel
// run), which Comlink's call proxies do not model; the replies by id are these few lines, and the
// realms stay two plain message handlers that the type checker sees apart (tsconfig.worker.json).
import { PROTOCOL_VERSION, type Event, type Msg, type Request } from './protocol';

/** What the client talks to: a Worker, or anything with its two members (the tests' fake). */
export interface Port {
  postMessage(message: unknown, transfer: Transferable[]): void;
  onmessage: ((ev: MessageEvent) => void) | null;
}

type Of<T extends Event['type']> = Extract<Event, { type: T }>;
/** Requests that expect a reply, by the reply's type. */
type Asking = Extract<Msg, { id: number }>;

export class CoreClient {
  private handlers = new Map<string, Set<(e: Event) => void>>();
  private waiters = new Map<number, { resolve: (e: Event) => void; reject: (err: Error) => void }>();
  private next = 1;

  constructor(private port: Port) {
    port.onmessage = (ev: MessageEvent<Event>) => this.dispatch(ev.data);
  }

  /** Sends a request (the protocol version is added). */
  send(r: Msg, transfer: Transferable[] = []) {
    this.port.postMessage({ v: PROTOCOL_VERSION, ...r } as Request, transfer);
  }

  /** Sends a request that the worker answers with an event of the same id (its own id is replaced). */
  request<T extends Event['type']>(r: Asking, reply: T): Promise<Of<T>> {
    const id = this.next++;
    return new Promise<Of<T>>((resolve, reject) => {
      this.waiters.set(id, {
        resolve: (e) =>
          e.type === reply
            ? resolve(e as Of<T>)
            : reject(new Error(`${r.type}: the worker answered ${e.type}, not ${reply}`)),
        reject,
      });
      this.send({ ...r, id });
    });
  }

  /** Calls `f` with every event of this type; returns the unsubscribe. */
  on<T extends Event['type']>(type: T, f: (e: Of<T>) => void): () => void {
    let set = this.handlers.get(type);
    if (!set) this.handlers.set(type, (set = new Set()));
    const g = f as (e: Event) => void;
    set.add(g);
    return () => set.delete(g);
  }

  /** Requests still waiting for their reply. */
  get pending(): number {
    return this.waiters.size;
  }

  private dispatch(e: Event) {
    if (!e || typeof e !== 'object' || typeof (e as { type?: unknown }).type !== 'string') return;
    const id = (e as { id?: unknown }).id;
    if (typeof id === 'number' && this.waiters.has(id)) {
      const w = this.waiters.get(id)!;
      this.waiters.delete(id);
      if (e.type === 'error') w.reject(new Error(`${e.where}: ${e.message}`));
      else w.resolve(e);
      return;
    }
    this.handlers.get(e.type)?.forEach((f) => f(e));
  }
}
