// The benchmark's memory probe (`scripts/bench-browser.mjs`) evaluates `facedynWasmBytes()` in each
// worker: the size of that worker's wasm memory, which grows and never shrinks.

/** Exposes `memory`'s size to the probe. */
export function exposeWasmMemory(memory: WebAssembly.Memory) {
  (self as unknown as { facedynWasmBytes: () => number }).facedynWasmBytes = () => memory.buffer.byteLength;
}
