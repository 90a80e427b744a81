// Writes a self-contained viewer page for a GLB: node tools/web/make_viewer.mjs MODEL.glb OUT.html
//
// The page shows the model with three.js (npm `three`, this folder's package.json) and orbit
// controls, and needs no network and no web server: three.js's ES modules and the GLB are
// embedded (base64) and loaded from blob: URLs, because browsers refuse to load module scripts
// or fetch files from a file:// page. When the first frame is drawn the page sets
// document.title to "ready"; with ?snapshot it also writes that frame, as a PNG data URL, into
// <pre id="snapshot"> (tests/test_web.cpp reads it with headless Chromium's --dump-dom).
import { readFileSync, writeFileSync, renameSync } from 'node:fs';
import { dirname, join, basename } from 'node:path';
import { fileURLToPath } from 'node:url';

const [glbPath, outPath] = process.argv.slice(2);
if (!glbPath || !outPath) {
  console.error('usage: node tools/web/make_viewer.mjs MODEL.glb OUT.html');
  process.exit(2);
}
const three = join(dirname(fileURLToPath(import.meta.url)), 'node_modules', 'three');
const b64 = (p) => readFileSync(p).toString('base64');
const modules = {
  core: b64(join(three, 'build/three.core.js')),
  three: b64(join(three, 'build/three.module.js')),
  bgu: b64(join(three, 'examples/jsm/utils/BufferGeometryUtils.js')),
  skel: b64(join(three, 'examples/jsm/utils/SkeletonUtils.js')),
  gltf: b64(join(three, 'examples/jsm/loaders/GLTFLoader.js')),
  orbit: b64(join(three, 'examples/jsm/controls/OrbitControls.js')),
};
const glb = b64(glbPath);
const name = basename(glbPath);

const app = `
import * as THREE from '@three';
import { GLTFLoader } from '@gltf';
import { OrbitControls } from '@orbit';
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.outputColorSpace = THREE.SRGBColorSpace;
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xd9d9d9);
scene.add(new THREE.HemisphereLight(0xffffff, 0x808080, 2.0));
const key = new THREE.DirectionalLight(0xffffff, 1.5);
key.position.set(1, 2, 3);
scene.add(key);
const camera = new THREE.PerspectiveCamera(30, window.innerWidth / window.innerHeight, 0.001, 1000);
const controls = new OrbitControls(camera, renderer.domElement);
const bytes = Uint8Array.from(atob(window.SURFTEX_GLB), (c) => c.charCodeAt(0));
new GLTFLoader().parse(bytes.buffer, '', (gltf) => {
  const model = gltf.scene;
  scene.add(model);
  const box = new THREE.Box3().setFromObject(model);
  const centre = box.getCenter(new THREE.Vector3());
  const radius = box.getSize(new THREE.Vector3()).length() / 2;
  const distance = radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2)) * 1.05;
  camera.position.copy(centre).add(new THREE.Vector3(0.45, 0.35, 1).normalize().multiplyScalar(distance));
  camera.near = distance / 100;
  camera.far = distance * 10;
  camera.updateProjectionMatrix();
  controls.target.copy(centre);
  controls.update();
  const frame = () => { controls.update(); renderer.render(scene, camera); requestAnimationFrame(frame); };
  renderer.render(scene, camera);
  // What was drawn, for tests: ?snapshot puts the canvas's pixels (PNG) into the page, which
  // headless Chromium's --dump-dom hands back, whatever its compositor shows at that moment.
  if (new URLSearchParams(location.search).has('snapshot')) {
    const pre = document.createElement('pre');
    pre.id = 'snapshot';
    pre.textContent = renderer.domElement.toDataURL('image/png');
    document.body.appendChild(pre);
  }
  document.title = 'ready';
  requestAnimationFrame(frame);
}, (err) => { document.title = 'error: ' + err; });
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});
`;

const html = `<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>surftex: ${name}</title>
<style>html, body { margin: 0; height: 100%; overflow: hidden; background: #d9d9d9 }
#note { position: fixed; left: 8px; bottom: 6px; font: 12px sans-serif; color: #333 }</style>
</head>
<body>
<div id="note">${name}: drag to turn, scroll to zoom (three.js ${JSON.parse(readFileSync(join(three, 'package.json'))).version})</div>
<script>
window.SURFTEX_GLB = "${glb}";
const SURFTEX_MODULES = ${JSON.stringify(modules)};
</script>
<script>
(async () => {
  const text = (k) => new TextDecoder().decode(Uint8Array.from(atob(SURFTEX_MODULES[k]), (c) => c.charCodeAt(0)));
  const url = (t) => URL.createObjectURL(new Blob([t], { type: 'text/javascript' }));
  const q = JSON.stringify;
  const core = url(text('core'));
  const three = url(text('three').replaceAll("'./three.core.js'", q(core)));
  const bare = (t) => t.replaceAll("from 'three'", 'from ' + q(three));
  const bgu = url(bare(text('bgu')));
  const skel = url(bare(text('skel')));
  const gltf = url(bare(text('gltf')).replace("'../utils/BufferGeometryUtils.js'", q(bgu)).replace("'../utils/SkeletonUtils.js'", q(skel)));
  const orbit = url(bare(text('orbit')));
  const app = ${JSON.stringify(app)}.replace("'@three'", q(three)).replace("'@gltf'", q(gltf)).replace("'@orbit'", q(orbit));
  try { await import(url(app)); } catch (e) { document.title = 'error: ' + e; }
})();
</script>
</body>
</html>
`;
const tmp = outPath + '.tmp-' + process.pid;
writeFileSync(tmp, html);
renameSync(tmp, outPath);  // atomic: no half-written page
