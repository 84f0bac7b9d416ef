import { copyFileSync, mkdirSync, readFileSync } from 'node:fs';
import { defineConfig, type Plugin } from 'vite';

// MediaPipe's face mesh (the photo texture's landmarks) is served by the site itself, from the
// package the project has: its script, graph, model data and wasm binaries, copied into dist/mediapipe/
// (16 MB, fetched only when a photo is dropped; not bundled: the package is a global script)
const MEDIAPIPE = [
  'face_mesh.js',
  'face_mesh.binarypb',
  'face_mesh_solution_packed_assets.data',
  'face_mesh_solution_packed_assets_loader.js',
  'face_mesh_solution_simd_wasm_bin.js',
  'face_mesh_solution_simd_wasm_bin.wasm',
  'face_mesh_solution_wasm_bin.js',
  'face_mesh_solution_wasm_bin.wasm',
];
function mediapipeAssets(): Plugin {
  return {
    name: 'facedyn-mediapipe-assets',
    apply: 'build',
    closeBundle() {
      const out = `${__dirname}/../dist/mediapipe`;
      mkdirSync(out, { recursive: true });
      for (const f of MEDIAPIPE) copyFileSync(`${__dirname}/../node_modules/@mediapipe/face_mesh/${f}`, `${out}/${f}`);
    },
  };
}

// The app lives in web/; `npm run build` writes a static site with relative paths to dist/.
export default defineConfig({
  plugins: [mediapipeAssets()],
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
        landmarks: `${__dirname}/landmarks.html`,
        'jspsych-facedyn': `${__dirname}/src/jspsych/plugin-facedyn.ts`,
      },
      preserveEntrySignatures: 'exports-only',
      output: { entryFileNames: (c) => (c.name === 'jspsych-facedyn' ? '[name].js' : 'assets/[name]-[hash].js') },
    },
  },
  // the core's version, which stimulus links carry (the example experiment makes its own)
  define: {
    __FACEDYN_VERSION__: JSON.stringify(
      /^version\s*=\s*"([^"]+)"/m.exec(readFileSync(`${__dirname}/../core-rs/Cargo.toml`, 'utf8'))?.[1] ?? '0.0.0',
    ),
  },
  worker: { format: 'es' },
  server: { port: 5173 },
});
