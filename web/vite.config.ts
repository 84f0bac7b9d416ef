import { defineConfig } from 'vite';

// The app lives in web/; `npm run build` writes a static site with relative paths to dist/.
export default defineConfig({
  root: __dirname,
  base: './',
  publicDir: '../public',
  build: { outDir: '../dist', emptyOutDir: true, target: 'es2022', chunkSizeWarningLimit: 800, rollupOptions: { input: { main: `${__dirname}/index.html`, embed: `${__dirname}/embed.html` } } },
  worker: { format: 'es' },
  server: { port: 5173 },
});
