// Proof in a real client: three.js (its GLTFLoader, in Node) loads a rigged face written by
// `maskle fit`, opens the jaw by rotating the jaw joint, skins the vertices the way three.js does on
// the GPU (SkinnedMesh.applyBoneTransform) and checks that the lower lip moves down and the upper lip
// stays; then the same for the lower_lip joint pulled down. Also checks that the rest pose reproduces the mesh (inverse bind matrices consistent).
// Usage: node threejs_check.mjs RIGGED.glb MARKERS.json   (exit 0 ok, 1 check failed, 2 bad input)
import fs from 'node:fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const [glbPath, markersPath] = process.argv.slice(2);
if (!glbPath || !markersPath || !glbPath.endsWith('.glb')) {
  console.error('usage: node threejs_check.mjs RIGGED.glb MARKERS.json');
  process.exit(2);
}
const fail = (msg) => {
  console.error(`threejs_check: FAIL: ${glbPath}: ${msg}`);
  process.exit(1);
};

const markers = JSON.parse(fs.readFileSync(markersPath, 'utf8')).markers;
const bytes = fs.readFileSync(glbPath);
const arrayBuffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);

const loader = new GLTFLoader();
// Node has no image decoding: textures (none in the bundled faces) load as empty textures.
loader.register(() => ({ name: 'maskle_stub_textures', loadTexture: () => Promise.resolve(new THREE.Texture()) }));
let gltf;
try {
  gltf = await new Promise((resolve, reject) => loader.parse(arrayBuffer, '', resolve, reject));
} catch (e) {
  fail(`GLTFLoader could not parse it: ${e && e.message ? e.message : e}`);
}
const scene = gltf.scene;
scene.updateMatrixWorld(true);

// The face: the skinned meshes (one per primitive, in primitive order) bound to a skeleton with a jaw.
const meshes = [];
scene.traverse((o) => {
  if (o.isSkinnedMesh && o.skeleton.getBoneByName('jaw')) meshes.push(o);
});
if (meshes.length === 0) fail('no skinned mesh with a joint named jaw');
const skeleton = meshes[0].skeleton;
for (const name of ['upper_lip', 'lower_lip', 'mouth_corner_L', 'mouth_corner_R', 'brow_L', 'brow_R', 'jaw'])
  if (!skeleton.getBoneByName(name)) fail(`the skeleton lacks the joint ${name}`);

// World positions of every face vertex: raw, and skinned with the current pose.
function positions(skinned) {
  const out = [];
  for (const m of meshes) {
    m.skeleton.update();
    const attr = m.geometry.getAttribute('position');
    for (let i = 0; i < attr.count; ++i) {
      const v = new THREE.Vector3().fromBufferAttribute(attr, i);
      if (skinned) m.applyBoneTransform(i, v);
      out.push(v.applyMatrix4(m.matrixWorld));
    }
  }
  return out;
}
const raw = positions(false);
const rest = positions(true);
for (const [name, index] of Object.entries(markers))
  if (!(index < raw.length)) fail(`marker ${name} = ${index} is beyond the ${raw.length} vertices three.js loaded`);

const mouthWidth = raw[markers.mouth_corner_left].distanceTo(raw[markers.mouth_corner_right]);
if (!(mouthWidth > 0)) fail('the mouth corners coincide');
let restError = 0;
for (let i = 0; i < raw.length; ++i) restError = Math.max(restError, raw[i].distanceTo(rest[i]));
if (restError > 1e-3 * mouthWidth)
  fail(`the rest pose moves vertices by ${restError} (inverse bind matrices inconsistent with the joints)`);

// Open the jaw: 20 degrees about the character's left axis (a positive angle lowers the chin).
const left = raw[markers.mouth_corner_left].clone().sub(raw[markers.mouth_corner_right]).normalize();
const eyes = raw[markers.eye_left_inner].clone().add(raw[markers.eye_right_inner]).multiplyScalar(0.5);
const mouth = raw[markers.mouth_corner_left].clone().add(raw[markers.mouth_corner_right]).multiplyScalar(0.5);
const up = eyes.sub(mouth);
up.sub(left.clone().multiplyScalar(up.dot(left))).normalize();
const jaw = skeleton.getBoneByName('jaw');
const jawWorld = new THREE.Quaternion();
jaw.getWorldQuaternion(jawWorld);
const jawRest = jaw.quaternion.clone();
const axisLocal = left.clone().applyQuaternion(jawWorld.clone().invert());
jaw.quaternion.multiply(new THREE.Quaternion().setFromAxisAngle(axisLocal, THREE.MathUtils.degToRad(20)));
scene.updateMatrixWorld(true);
const jawPosed = positions(true);
jaw.quaternion.copy(jawRest);

// Then pull the lower_lip joint down by 0.1 mouth widths (in its parent's frame).
const lip = skeleton.getBoneByName('lower_lip');
const lipRest = lip.position.clone();
const parentWorld = new THREE.Quaternion();
lip.parent.getWorldQuaternion(parentWorld);
lip.position.add(up.clone().multiplyScalar(-0.1 * mouthWidth).applyQuaternion(parentWorld.clone().invert()));
scene.updateMatrixWorld(true);
const lipPosed = positions(true);
lip.position.copy(lipRest);

// Lip vertices: within 0.15 mouth widths of the outer lip marker, and on its side of the mouth
// slit (above upper_lip_bottom for the upper lip, below lower_lip_top for the lower lip).
const height = (i) => raw[i].dot(up);
const near = (marker, side) => {
  const c = raw[markers[marker]];
  const r = 0.15 * mouthWidth;
  const out = [];
  for (let i = 0; i < raw.length; ++i) if (raw[i].distanceTo(c) < r && side(height(i))) out.push(i);
  return out;
};
const lower = near('lower_lip_bottom', (h) => h < height(markers.lower_lip_top));
const upper = near('upper_lip_top', (h) => h > height(markers.upper_lip_bottom));
if (lower.length < 3 || upper.length < 3) fail(`too few lip vertices (lower ${lower.length}, upper ${upper.length})`);
const down = (posed, ids) => ids.map((i) => -posed[i].clone().sub(raw[i]).dot(up));
const moved = (posed, ids) => Math.max(...ids.map((i) => posed[i].distanceTo(raw[i])));
const mean = (a) => a.reduce((s, x) => s + x, 0) / a.length;
const mm = (x) => (1000 * x).toFixed(2);

const jawDown = down(jawPosed, lower);
const jawMean = mean(jawDown);
const jawMovers = jawDown.filter((d) => d > 1e-3 * mouthWidth).length;
const jawUpper = moved(jawPosed, upper);
const lipMean = mean(down(lipPosed, lower));
const lipUpper = moved(lipPosed, upper);
console.log(
  `threejs_check: three r${THREE.REVISION}: ${raw.length} vertices, rest pose error ${mm(restError)} mm (mouth width ` +
    `${mm(mouthWidth)} mm); jaw +20 deg: lower lip (${lower.length} vertices) down ${mm(jawMean)} mm mean, ` +
    `${jawMovers} move; upper lip (${upper.length} vertices) moves ${mm(jawUpper)} mm at most; lower_lip joint ` +
    `down ${mm(0.1 * mouthWidth)} mm: lower lip down ${mm(lipMean)} mm mean, upper lip ${mm(lipUpper)} mm at most`,
);
if (!(jawMean > 0.02 * mouthWidth)) fail(`opening the jaw moves the lower lip down only ${mm(jawMean)} mm on average`);
if (!(jawMovers * 2 >= lower.length)) fail(`opening the jaw moves only ${jawMovers} of ${lower.length} lower-lip vertices`);
if (!(jawUpper < 0.1 * jawMean)) fail(`the upper lip moves ${mm(jawUpper)} mm with the jaw`);
if (!(lipMean > 0.05 * mouthWidth)) fail(`the lower_lip joint moves the lower lip only ${mm(lipMean)} mm`);
if (!(lipUpper < 0.1 * lipMean)) fail(`the upper lip moves ${mm(lipUpper)} mm with the lower_lip joint`);
console.log('threejs_check: ok');
