import { readFileSync } from 'node:fs';
import { defineConfig } from 'vite';

// The app lives in web/; `npm run build` writes a static site with relative paths to dist/.
export default defineConfig({
  root: __dirname,
  base: './',
  publicDir: '../public',
  build: {
    outDir: '../dist',
    emptyOutDir: true,
    target: 'es2022',
    chunkSizeWarningLimit: 800,
    rollupOptions: {
      // the app, the embeddable player, the example experiment, and the jsPsych plugin as a module of
      // its own at a stable name (an experiment imports `jspsych-facedyn.js`)
      input: {
        main: `${__dirname}/index.html`,
        embed: `${__dirname}/embed.html`,
        example: `${__dirname}/example-experiment.html`,
        'jspsych-facedyn': `${__dirname}/src/jspsych/plugin-facedyn.ts`,
      },
      preserveEntrySignatures: 'exports-only',
      output: { entryFileNames: (c) => (c.name === 'jspsych-facedyn' ? '[name].js' : 'assets/[name]-[hash].js') },
    },
  },
  // the core's version, which stimulus links carry (the example experiment makes its own)
  define: { __FACEDYN_VERSION__: JSON.stringify(/^version\s*=\s*"([^"]+)"/m.exec(readFileSync(`${__dirname}/../core-rs/Cargo.toml`, 'utf8'))?.[1] ?? '0.0.0') },
  worker: { format: 'es' },
  server: { port: 5173 },
});
