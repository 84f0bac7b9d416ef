// The long fuzz run (`npm run fuzz`), apart from `npm test`: its time comes from FUZZ_SECONDS.
import { defineConfig } from 'vitest/config';

export default defineConfig({
  test: {
    include: ['tests/fuzz/**/*.fuzz.ts'],
    environment: 'node',
    testTimeout: 24 * 3600 * 1000,
  },
});
