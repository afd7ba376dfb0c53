// Builds into the Python package (cosim/studio/static), which is committed: pip and `make run` need no npm.
import { defineConfig } from 'vite';

export default defineConfig({
  base: '/',
  build: {
    outDir: '../cosim/studio/static',
    emptyOutDir: true,
    assetsDir: 'assets',
    sourcemap: false,
  },
});
