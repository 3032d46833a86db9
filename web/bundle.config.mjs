// Rollup config of the served page: web/app.js with the parts of three.js it
// uses (tree-shaken from node_modules/three), the wasm module left external;
// the build minifies the result with terser. Run by wasm_runtime/CMakeLists.txt:
//   rollup -c web/bundle.config.mjs --environment OUT:<file>
import { resolve } from 'node:path';

const here = new URL('.', import.meta.url).pathname, three = resolve(here, '../node_modules/three');
export default {
  input: resolve(here, 'app.js'),
  external: ['./mg_wasm.mjs'],
  output: { file: process.env.OUT, format: 'es' },
  plugins: [{
    name: 'three-from-node-modules',  // the page's import map, for the bundler
    resolveId(id) {
      if (id === 'three') return `${three}/build/three.module.js`;
      if (id.startsWith('three/addons/')) return `${three}/examples/jsm/${id.slice('three/addons/'.length)}`;
      return null;
    },
  }],
};
