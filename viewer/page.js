// GestureXL viewer page: plays the BVH figures embedded by `gesturexl view` with three.js.
// The clock: while the main speaker's audio plays, motion time is its currentTime (so seek, pause and speed
// changes cannot drift); elsewhere a wall clock scaled by the speed. Other audio follows the motion time.
// window.gxl is the test hook: ready, frames, fps, duration, figures, time(), seek(t), play(), pause(),
// jointPositions(figure, frame) (BVH coordinates, cm, every node in file order) and screenPoints(figure).
import * as THREE from 'three';
import { BVHLoader } from 'three/addons/loaders/BVHLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const data = JSON.parse(document.getElementById('gxl-data').textContent);
const COLORS = { main: 0xff8c1a, interlocutor: 0x2ec4ff, compare: [0x8ee05a, 0xe05ad0, 0xf0e050, 0xb0b0ff] };
const BONE_RADIUS = 1.6; // cm

const view = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0x1d2027);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(200, 400, 300);
scene.add(sun);
const camera = new THREE.PerspectiveCamera(40, 1, 1, 20000);
const controls = new OrbitControls(camera, renderer.domElement);

// ---- figures
const up = new THREE.Vector3(0, 1, 0);
const cylinder = new THREE.CylinderGeometry(BONE_RADIUS, BONE_RADIUS, 1, 8, 1);
const figures = [];
let compareIndex = 0;
for (const f of data.figures) {
  const { skeleton, clip } = new BVHLoader().parse(f.bvh);
  const color = f.role === 'compare' ? COLORS.compare[compareIndex++ % COLORS.compare.length] : COLORS[f.role];
  const inner = new THREE.Group(); // BVH coordinates
  inner.position.set(-f.place.cx, 0, -f.place.cz);
  inner.add(skeleton.bones[0]);
  const outer = new THREE.Group(); // placement in the scene
  outer.rotation.y = f.place.yaw;
  outer.position.set(f.place.x, 0, f.place.z);
  outer.add(inner);
  scene.add(outer);
  const helper = new THREE.SkeletonHelper(inner);
  helper.setColors(new THREE.Color(color).offsetHSL(0, 0, 0.2), new THREE.Color(color).offsetHSL(0, 0, 0.2));
  scene.add(helper);
  const material = new THREE.MeshStandardMaterial({ color, roughness: 0.6 });
  const limbs = [];
  for (const b of skeleton.bones) {
    if (!b.parent || !b.parent.isBone) continue;
    const mesh = new THREE.Mesh(cylinder, material);
    scene.add(mesh);
    limbs.push({ child: b, parent: b.parent, mesh });
  }
  // Tracks bind by joint name (End Sites have no tracks); sampled directly, so a frame time is exact.
  const byName = new Map(skeleton.bones.filter((b) => b.name !== 'ENDSITE').map((b) => [b.name, b]));
  const channels = clip.tracks.map((tr) => {
    const dot = tr.name.lastIndexOf('.');
    return { bone: byName.get(tr.name.slice(0, dot)), prop: tr.name.slice(dot + 1), interp: tr.createInterpolant() };
  });
  const times = clip.tracks[0].times;
  figures.push({ label: f.label, role: f.role, speaker: f.speaker, color, bones: skeleton.bones, inner, outer, limbs,
                 channels, times, lastTime: times[times.length - 1], el: null, dot: null });
}
const duration = Math.max(...figures.map((f) => f.lastTime));

function pose(fig, t) {
  const tt = Math.min(Math.max(t, 0), fig.lastTime);
  for (const c of fig.channels) {
    const v = c.interp.evaluate(tt);
    if (c.prop === 'position') c.bone.position.fromArray(v);
    else c.bone.quaternion.fromArray(v);
  }
}

const va = new THREE.Vector3(), vb = new THREE.Vector3();
function updateLimbs(fig) {
  for (const l of fig.limbs) {
    va.setFromMatrixPosition(l.child.matrixWorld);
    vb.setFromMatrixPosition(l.parent.matrixWorld);
    const len = va.distanceTo(vb);
    l.mesh.visible = len > 1e-6;
    if (!l.mesh.visible) continue;
    l.mesh.position.addVectors(va, vb).multiplyScalar(0.5);
    l.mesh.quaternion.setFromUnitVectors(up, vb.sub(va).divideScalar(len));
    l.mesh.scale.set(1, len, 1);
  }
}

// ---- camera and floor from the frame-0 poses
for (const f of figures) pose(f, 0);
scene.updateMatrixWorld(true);
const box = new THREE.Box3();
for (const f of figures) for (const b of f.bones) box.expandByPoint(va.setFromMatrixPosition(b.matrixWorld));
const size = box.getSize(new THREE.Vector3());
const centre = box.getCenter(new THREE.Vector3());
const floorY = box.min.y;
const span = Math.max(size.x, size.z, 200);
const grid = new THREE.GridHelper(Math.ceil(span * 3 / 100) * 100, Math.ceil(span * 3 / 50), 0x56607a, 0x353b48);
grid.position.set(centre.x, floorY, centre.z);
scene.add(grid);
const dyadic = figures.some((f) => f.role === 'interlocutor');
const dir = (dyadic ? new THREE.Vector3(1, 0.3, 0.45) : new THREE.Vector3(0.35, 0.2, 1)).normalize();
const dist = 1.5 * Math.max(size.length(), 200) / (2 * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)));
controls.target.copy(centre);
camera.position.copy(centre).addScaledVector(dir, dist);
camera.far = dist * 20;
controls.update();

// ---- labels, captions, speech indicators
const labels = document.getElementById('labels');
const speechBar = document.getElementById('speech');
const speakerDots = data.speakers.map((s, i) => {
  if (!s.name) return null;
  const span = document.createElement('span');
  span.textContent = ' ' + s.name;
  const dot = document.createElement('span');
  dot.className = 'dot';
  span.appendChild(dot);
  speechBar.appendChild(span);
  return dot;
});
for (const f of figures) {
  f.el = document.createElement('div');
  f.el.className = 'label';
  f.el.textContent = f.label;
  f.el.style.color = '#' + new THREE.Color(f.color).getHexString();
  if (f.role !== 'compare') {
    f.dot = document.createElement('span');
    f.dot.className = 'dot';
    f.el.appendChild(f.dot);
  }
  labels.appendChild(f.el);
}
const captions = [document.getElementById('cap0'), document.getElementById('cap1')];

function wordIndex(words, t) {
  let lo = 0, hi = words.length - 1, at = -1;
  while (lo <= hi) { // last word starting at or before t
    const m = (lo + hi) >> 1;
    if (words[m][0] <= t) { at = m; lo = m + 1; } else hi = m - 1;
  }
  return at;
}

function updateCaption(i, t) {
  const s = data.speakers[i], el = captions[i];
  el.replaceChildren();
  if (!s || !s.words.length) return;
  const at = wordIndex(s.words, t);
  if (at < 0 || t - s.words[at][1] > 1.5) return; // silence for a while: no caption
  const who = document.createElement('span');
  who.className = 'who';
  who.textContent = s.name;
  el.appendChild(who);
  for (let k = Math.max(0, at - 7); k <= at; ++k) {
    if (s.words[at][0] - s.words[k][1] > 2.0) continue;
    const w = document.createElement('span');
    w.textContent = s.words[k][2] + ' ';
    if (k === at && t < s.words[k][1]) w.className = 'now';
    el.appendChild(w);
  }
}

function speaking(i, t) {
  const s = data.speakers[i];
  if (!s) return false;
  const k = Math.floor(t * data.fps);
  return k >= 0 && k < s.active.length && s.active[k] === '1';
}

// ---- audio and the clock
const audios = data.speakers.map((s) => {
  if (!s.audio) return null;
  const a = document.createElement('audio');
  a.src = s.audio;
  a.preload = 'auto';
  document.body.appendChild(a);
  return a;
});
let t = 0, playing = false, speed = 1, wallStart = 0, tStart = 0;
const seekEl = document.getElementById('seek'), timeEl = document.getElementById('time');
const playEl = document.getElementById('play'), speedEl = document.getElementById('speed');
seekEl.max = String(duration);

function audible(a, time) { return a && a.readyState >= 1 && time < a.duration - 0.02; }

function syncAudio() {
  for (const a of audios) {
    if (!a) continue;
    a.playbackRate = speed;
    if (playing && audible(a, t)) {
      if (Math.abs(a.currentTime - t) > 0.08) a.currentTime = t;
      if (a.paused) a.play().catch(() => { /* autoplay refused: the motion plays on the wall clock */ });
    } else {
      if (!a.paused) a.pause();
      if (!playing && a.readyState >= 1) a.currentTime = Math.min(t, a.duration || 0);
    }
  }
}

function restartClock() { wallStart = performance.now(); tStart = t; }

function tick() {
  if (!playing) return;
  const m = audios[0];
  if (m && !m.paused && !m.ended && !m.seeking && audible(m, m.currentTime)) {
    t = m.currentTime;
    restartClock();
  } else {
    t = tStart + (performance.now() - wallStart) / 1000 * speed;
  }
  if (t >= duration) { t = duration; setPlaying(false); }
  for (const a of audios.slice(1))
    if (a && !a.paused && Math.abs(a.currentTime - t) > 0.08) a.currentTime = t;
  if (audios.some((a) => a && playing && a.paused && audible(a, t))) syncAudio();
  draw();
  requestAnimationFrame(tick);
}

function setPlaying(on) {
  if (on && t >= duration) t = 0;
  playing = on;
  playEl.innerHTML = on ? '&#10074;&#10074;' : '&#9654;';
  restartClock();
  syncAudio();
  if (on) requestAnimationFrame(tick);
  else draw();
}

function seek(time) {
  t = Math.min(Math.max(Number(time) || 0, 0), duration);
  restartClock();
  syncAudio();
  draw();
}

playEl.addEventListener('click', () => setPlaying(!playing));
seekEl.addEventListener('input', () => seek(seekEl.value));
speedEl.addEventListener('change', () => { speed = Number(speedEl.value); restartClock(); syncAudio(); });
window.addEventListener('keydown', (e) => { if (e.code === 'Space' && e.target.tagName !== 'SELECT') { e.preventDefault(); setPlaying(!playing); } });
controls.addEventListener('change', () => { if (!playing) draw(); });

// ---- drawing
function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h, true);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', () => { resize(); draw(); });

function project(p) {
  const v = p.clone().project(camera);
  return [(v.x + 1) / 2 * view.clientWidth, (1 - v.y) / 2 * view.clientHeight, v.z];
}

function draw() {
  for (const f of figures) pose(f, t);
  scene.updateMatrixWorld(true);
  for (const f of figures) updateLimbs(f);
  renderer.render(scene, camera);
  for (const f of figures) {
    let top = -Infinity;
    const head = new THREE.Vector3();
    for (const b of f.bones) { va.setFromMatrixPosition(b.matrixWorld); if (va.y > top) { top = va.y; head.copy(va); } }
    head.y += 18;
    const [x, y, z] = project(head);
    f.el.style.display = z < 1 ? '' : 'none';
    f.el.style.left = x + 'px';
    f.el.style.top = Math.max(y, 28) + 'px';
    if (f.dot) f.dot.classList.toggle('on', speaking(f.speaker, t));
  }
  speakerDots.forEach((d, i) => d && d.classList.toggle('on', speaking(i, t)));
  updateCaption(0, t);
  updateCaption(1, t);
  seekEl.value = String(t);
  timeEl.textContent = t.toFixed(2) + ' / ' + duration.toFixed(2) + ' s';
}

function hashTime() {
  const m = /(?:^#|&)t=([0-9.eE+-]+)/.exec(location.hash);
  return m ? Number(m[1]) : null;
}
window.addEventListener('hashchange', () => { const h = hashTime(); if (h !== null) { setPlaying(false); seek(h); } });

// ---- test hook
window.gxl = {
  ready: false,
  frames: data.frames,
  fps: data.fps,
  duration,
  figures: figures.map((f) => ({ label: f.label, role: f.role, nodes: f.bones.length, frames: f.times.length })),
  time: () => t,
  playing: () => playing,
  seek: (s) => { setPlaying(false); seek(s); },
  play: () => setPlaying(true),
  pause: () => setPlaying(false),
  // Every node (joints and End Sites, BVH file order) of figure `i` at frame `k`, in the BVH's own coordinates.
  jointPositions(i, k) {
    const f = figures[i];
    pose(f, f.times[k]);
    f.outer.updateMatrixWorld(true);
    const out = [];
    for (const b of f.bones) {
      va.setFromMatrixPosition(b.matrixWorld);
      f.inner.worldToLocal(va);
      out.push(va.x, va.y, va.z);
    }
    pose(f, t);
    f.outer.updateMatrixWorld(true);
    return out;
  },
  // Canvas pixel coordinates [x, y] of every node of figure `i` at the current time.
  screenPoints(i) {
    return figures[i].bones.map((b) => project(va.setFromMatrixPosition(b.matrixWorld)).slice(0, 2));
  },
};

resize();
const start = hashTime();
seek(start !== null ? start : 0);
window.gxl.ready = true;
