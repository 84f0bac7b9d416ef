// The Player.js receiver side (https://github.com/embedly/player.js, its "Open Player Spec"): JSON
// messages over postMessage with `context: "player.js"`. The parent sends `{context, method, value?,
// listener?}`; the player answers getters with `{context, version, event: method, value, listener}` and
// sends events to the listeners the parent added. Hand-written (≈ 90 lines) rather than the `player.js`
// package: that package's receiver is a global-script build, trusts `document.referrer` for the origin
// and accepts any method name the parent sends; here only well-formed messages from the parent window
// with a known method and a value of the right type get through.

export const CONTEXT = 'player.js';
export const VERSION = '0.0.11';
export const EVENTS = ['ready', 'play', 'pause', 'ended', 'timeupdate', 'error'] as const;
export const METHODS = [
  'play',
  'pause',
  'getPaused',
  'getDuration',
  'getCurrentTime',
  'setCurrentTime',
  'addEventListener',
  'removeEventListener',
] as const;
export type PlayerEvent = (typeof EVENTS)[number];
export type PlayerMethod = (typeof METHODS)[number];

/** A message from the parent, checked; null when it is not a well-formed Player.js method call. */
export interface Call {
  method: PlayerMethod;
  value?: string | number;
  /** The parent's listener id, sent back as it came (a string or a number). */
  listener: string | number | null;
}

/** Parses a parent's message (a JSON string or an object). */
export function parseCall(data: unknown): Call | null {
  let d: unknown = data;
  if (typeof data === 'string') {
    if (data.length > 4096) return null;
    try {
      d = JSON.parse(data);
    } catch {
      return null;
    }
  }
  if (typeof d !== 'object' || d === null || Array.isArray(d)) return null;
  const o = d as Record<string, unknown>;
  if (o.context !== CONTEXT || typeof o.method !== 'string' || !(METHODS as readonly string[]).includes(o.method))
    return null;
  const method = o.method as PlayerMethod;
  const listener =
    o.listener === undefined || o.listener === null
      ? null
      : typeof o.listener === 'string' || (typeof o.listener === 'number' && Number.isFinite(o.listener))
        ? o.listener
        : undefined;
  if (listener === undefined) return null;
  if (method === 'setCurrentTime') {
    if (typeof o.value !== 'number' || !Number.isFinite(o.value) || o.value < 0) return null;
    return { method, value: o.value, listener };
  }
  if (method === 'addEventListener' || method === 'removeEventListener') {
    if (typeof o.value !== 'string' || !(EVENTS as readonly string[]).includes(o.value)) return null;
    return { method, value: o.value, listener };
  }
  return { method, listener };
}

/** What the player does for each method. */
export interface Handlers {
  play(): void;
  pause(): void;
  paused(): boolean;
  duration(): number;
  currentTime(): number;
  setCurrentTime(s: number): void;
}

/** The receiver: listens to the parent window, sends events to the listeners it added. */
export class Receiver {
  private listeners = new Map<PlayerEvent, (string | number | null)[]>();
  private isReady = false;
  private readyValue: unknown = null;
  constructor(
    private h: Handlers,
    private target: { postMessage(msg: string, origin: string): void } | null = window.parent !== window
      ? window.parent
      : null,
  ) {
    window.addEventListener('message', (e) => {
      if (!this.target || e.source !== (this.target as unknown as MessageEventSource)) return;
      const c = parseCall(e.data);
      if (c) this.receive(c);
    });
  }
  receive(c: Call) {
    switch (c.method) {
      case 'addEventListener': {
        const ev = c.value as PlayerEvent;
        const l = this.listeners.get(ev) ?? [];
        if (!l.includes(c.listener)) l.push(c.listener);
        this.listeners.set(ev, l);
        if (ev === 'ready' && this.isReady) this.send('ready', this.readyValue, c.listener);
        return;
      }
      case 'removeEventListener': {
        const ev = c.value as PlayerEvent;
        this.listeners.set(
          ev,
          (this.listeners.get(ev) ?? []).filter((x) => x !== c.listener),
        );
        return;
      }
      case 'play':
        return this.h.play();
      case 'pause':
        return this.h.pause();
      case 'setCurrentTime':
        return this.h.setCurrentTime(c.value as number);
      case 'getPaused':
        return this.send('getPaused', this.h.paused(), c.listener);
      case 'getDuration':
        return this.send('getDuration', this.h.duration(), c.listener);
      case 'getCurrentTime':
        return this.send('getCurrentTime', this.h.currentTime(), c.listener);
    }
  }
  /** Says `ready` (to its listeners, or once to the parent when none has been added yet). */
  ready(src: string) {
    this.isReady = true;
    this.readyValue = { src, events: EVENTS, methods: METHODS };
    if (!this.emit('ready', this.readyValue)) this.send('ready', this.readyValue, null);
  }
  emit(event: PlayerEvent, value?: unknown): boolean {
    const l = this.listeners.get(event);
    if (!l || l.length === 0) return false;
    for (const id of l) this.send(event, value, id);
    return true;
  }
  private send(event: string, value: unknown, listener: string | number | null) {
    if (!this.target) return;
    const msg: Record<string, unknown> = { context: CONTEXT, version: VERSION, event };
    if (value !== undefined && value !== null) msg.value = value;
    if (listener !== null) msg.listener = listener;
    this.target.postMessage(JSON.stringify(msg), '*');
  }
}
