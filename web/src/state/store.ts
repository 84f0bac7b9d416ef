// The page's pipeline of results, one named signal per step: the recording → its preparation → the
// correspondences → the talker's calibration → the inversion → the stimulus. Setting a step clears every
// step after it (each is derived from the ones before: nothing of an earlier recording, or of the demo,
// survives a new one), and every change is announced to the step's subscribers (the panels, which redraw
// from it). A step's value may be updated in place with `touch` (an inversion's progress) without
// clearing the later ones.
//
// Hand-written: six signals with an order are these lines; a signals library (preact's, solid's)
// would bring a dependency graph and scheduling this page does not need.

/** A value with a name that can be read, set and subscribed to. */
export interface Signal<T> {
  readonly name: string;
  get(): T;
  set(v: T): void;
  /** Calls `f(value)` after each set or touch; returns the unsubscribe. */
  subscribe(f: (v: T) => void): () => void;
  /** Announces a change made in place. */
  touch(): void;
}

export function signal<T>(name: string, initial: T): Signal<T> {
  let value = initial;
  const subs = new Set<(v: T) => void>();
  const notify = () => [...subs].forEach((f) => f(value));
  return {
    name,
    get: () => value,
    set(v: T) {
      value = v;
      notify();
    },
    subscribe(f) {
      subs.add(f);
      return () => subs.delete(f);
    },
    touch: notify,
  };
}

/** The steps in order. */
export const STEPS = ['recording', 'preparation', 'correspondences', 'calibration', 'inversion', 'stimulus'] as const;
export type Step = (typeof STEPS)[number];

/** A pipeline over the value types `V` (one per step; `null` = not done). */
export interface Pipeline<V extends Record<Step, unknown>> {
  readonly signals: { [K in Step]: Signal<V[K] | null> };
  get<K extends Step>(step: K): V[K] | null;
  /** Sets a step's result and clears every later step (the later ones first, then this one is set). */
  set<K extends Step>(step: K, value: V[K] | null): void;
  /** Clears this step and every later one. */
  clear(step: Step): void;
  subscribe<K extends Step>(step: K, f: (v: V[K] | null) => void): () => void;
}

export function createPipeline<V extends Record<Step, unknown>>(): Pipeline<V> {
  const signals = Object.fromEntries(STEPS.map((s) => [s, signal<unknown>(s, null)])) as {
    [K in Step]: Signal<V[K] | null>;
  };
  const clearAfter = (step: Step) => {
    for (const later of STEPS.slice(STEPS.indexOf(step) + 1).reverse()) {
      if (signals[later].get() !== null) signals[later].set(null);
    }
  };
  return {
    signals,
    get: (step) => signals[step].get(),
    set(step, value) {
      clearAfter(step);
      signals[step].set(value);
    },
    clear(step) {
      clearAfter(step);
      if (signals[step].get() !== null) signals[step].set(null);
    },
    subscribe: (step, f) => signals[step].subscribe(f),
  };
}
