import { defineConfig } from 'vitest/config';

export default defineConfig({
  test: {
    include: ['tests/unit/**/*.test.ts', 'tests/wasm/**/*.test.ts'],
    environment: 'node',
    testTimeout: 60000,
    // the wasm module and the native answers the tests read, built when missing
    globalSetup: ['tests/setup/built.ts'],
    // every core: vitest's default (the cores less one) is one worker on a 2-core machine, and the
    // wasm files (a calibration, two segments' engines) then run one after the other
    maxWorkers: '100%',
  },
});
