// ease-gltf preview: the original and the eased glTF side by side, in step.
//
// Both files are parsed from the base64 GLBs in the page (THREE.GLTFLoader, no network); one
// clock (a frame index at the tool's --fps) drives both AnimationMixers. For the chosen node:
// ghosts at every frame (translucent copies of its mesh, or dots), its path, the key poses
// (key-frames from the tool's analysis, embedded as JSON), and under each view the speed graph
// and spacing chart with the measured Δ per subsequence. `window.preview` is the hook the
// browser test reads the scene through.
'use strict';

const DATA = JSON.parse(document.getElementById('data').textContent);
const FPS = DATA.fps;
const state = { anim: 0, node: null, frame: 0, frames: 1, playing: false, ready: false, errors: [], leftOut: [], marks: {} };
const mark = (what) => { state.marks[what] = Math.round(performance.now()); };
mark('script');
const sides = [];

function el(tag, attrs, parent) {
  const e = Object.assign(document.createElement(tag), attrs || {});
  if (parent) parent.appendChild(e);
  return e;
}

function base64Buffer(id) {
  const bin = atob(document.getElementById(id).textContent);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes.buffer;
}

// What three.js r147 cannot play, left out of the copy of the file it is given (a GLTFLoader
// plugin, before anything is loaded) and stated on the page; the files and the tool's analysis
// are untouched. r147 loads a channel without a target node (valid glTF: KHR_animation_pointer,
// or "ignore the channel") as node `undefined` and throws (fixed after r147: three.js PR #24770);
// its KeyframeTrack throws on a sampler without keys (invalid glTF: magnum's test file).
const UNPLAYABLE = {
  'without a target node (KHR_animation_pointer)': (ch) => ch.target === undefined || ch.target.node === undefined,
  'without keys': (ch, an, json) => {
    const sampler = (an.samplers || [])[ch.sampler];
    const input = sampler && (json.accessors || [])[sampler.input];
    return !input || !(input.count > 0);
  },
};

// A file without a scene (valid glTF: nothing need be drawn) gets one of its root nodes (those
// no node has as a child), so that its animated nodes are drawn and move (magnum's test files).
function sceneOfRoots(json) {
  if ((json.scenes || []).length || !(json.nodes || []).length) return false;
  const children = new Set((json.nodes || []).flatMap((n) => n.children || []));
  json.scenes = [{ nodes: json.nodes.map((_, i) => i).filter((i) => !children.has(i)) }];
  json.scene = 0;
  return true;
}

function leaveOutUnplayable(parser, leftOut) {
  return {
    name: 'EASE_GLTF_preview_unplayable',
    beforeRoot() {
      leftOut.sceneAdded = sceneOfRoots(parser.json);
      for (const an of parser.json.animations || []) {
        an.channels = (an.channels || []).filter((ch) => {
          const why = Object.keys(UNPLAYABLE).find((k) => UNPLAYABLE[k](ch, an, parser.json));
          if (why) leftOut.channels[why] = (leftOut.channels[why] || 0) + 1;
          return !why;
        });
      }
      return null;
    },
  };
}

// Parses one embedded GLB; resolves to the glTF with `leftOut` (channels left out, by reason;
// whether a scene was added) and `nodeObjects` (glTF node index -> Object3D: the loader's own,
// cached, not parser.associations: r147 shares one mapping between a mesh and its clones, so
// every node instancing a one-primitive mesh maps to the last of them, fixtures/sparse.gltf).
function parseGlb(id) {
  mark('decode ' + id);
  const leftOut = { channels: {}, sceneAdded: false };
  const loader = new THREE.GLTFLoader().register((parser) => leaveOutUnplayable(parser, leftOut));
  return new Promise((resolve, reject) => loader.parse(base64Buffer(id), '', resolve, reject)).then((gltf) =>
    Promise.all((gltf.parser.json.nodes || []).map((_, i) => gltf.parser.getDependency('node', i))).then((nodeObjects) =>
      Object.assign(gltf, { leftOut, nodeObjects })));
}

// One visible line on what the viewer left out, per side ('' when nothing).
function leftOutLine(list) {
  const parts = list.map((gltf, i) => {
    const reasons = Object.entries(gltf.leftOut.channels).map(([why, n]) => `${n} ${n === 1 ? 'channel' : 'channels'} ${why}`);
    return reasons.length ? `${DATA.sides[i].label}: ${reasons.join(', ')}` : '';
  }).filter(Boolean);
  return parts.length ? `three.js r${THREE.REVISION} (the viewer) cannot play these animation channels, left out of the views: ${parts.join('; ')}` : '';
}

// three.js binds each animation track to its node by searching the whole tree by name (a
// 10,000-node file: 10^8 visits, seconds); index the names once per root instead. GLTFLoader
// makes node names unique; anything not found falls back to three's own search.
const byName = new WeakMap();
const findNode = THREE.PropertyBinding.findNode;
THREE.PropertyBinding.findNode = (root, name) => {
  if (!byName.has(root)) {
    const map = new Map();
    root.traverse((o) => {
      if (o.name && !map.has(o.name)) map.set(o.name, o);
      map.set(o.uuid, o);
    });
    byName.set(root, map);
  }
  return byName.get(root).get(name) || findNode(root, name);
};

// ---- layout -------------------------------------------------------------------------------

const app = document.getElementById('app');
const bar = el('div', { id: 'bar' }, app);
el('span', { textContent: 'animation' }, bar);
const animMenu = el('select', { id: 'anim' }, bar);
el('span', { textContent: 'node' }, bar);
const nodeMenu = el('select', { id: 'node' }, bar);
const prevBtn = el('button', { id: 'prev', textContent: '◀ frame' }, bar);
const playBtn = el('button', { id: 'play', textContent: 'play' }, bar);
const nextBtn = el('button', { id: 'next', textContent: 'frame ▶' }, bar);
const scrub = el('input', { id: 'scrub', type: 'range', min: 0, max: 0, step: 1, value: 0 }, bar);
const label = el('span', { id: 'label' }, bar);
const notes = el('div', { id: 'notes', textContent: DATA.notes.join('; ') }, app);
const problem = el('div', { id: 'problem' }, app); // what the viewer cannot show, one line
const cols = el('div', { id: 'cols' }, app);

// ---- one side: scene, camera, renderer, mixer, charts ----------------------------------------

function makeSide(d, gltf) {
  const col = el('div', { className: 'col' }, cols);
  el('h2', { textContent: d.label + ': ' + d.file }, col);
  const canvas = el('canvas', { width: 640, height: 420 }, col);
  const chart = el('canvas', { width: 640, height: 220 }, col);
  const deltas = el('div', { className: 'deltas' }, col);
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.outputEncoding = THREE.sRGBEncoding;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x30343a);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 1.0));
  const sun = new THREE.DirectionalLight(0xffffff, 0.8);
  sun.position.set(3, 10, 6);
  scene.add(sun);
  // a file without scenes still loads (its animations then move nothing that is drawn)
  const root = gltf.scene || gltf.scenes[0] || new THREE.Group();
  scene.add(root);
  const overlay = new THREE.Group(); // ghosts, path, key poses of the chosen node
  scene.add(overlay);
  const nodes = new Map(); // glTF node index -> Object3D, for the nodes in the scene shown
  gltf.nodeObjects.forEach((o, i) => { if (isAncestor(root, o)) nodes.set(i, o); });
  const camera = new THREE.PerspectiveCamera(40, canvas.width / canvas.height, 0.01, 1000);
  return { d, gltf, scene, root, overlay, nodes, camera, renderer, chart, deltas, mixer: new THREE.AnimationMixer(root), action: null, track: [] };
}

// The clip's pose at time t: the action restarted and advanced by t (LoopOnce, clamped, so the
// last frame shows the last key rather than wrapping to the first).
// World matrices are left to the caller: the renderer updates them for drawing, and the ghosts
// update only the chosen node's (a 10,000-node scene would cost that many per frame).
function pose(s, t) {
  if (s.action) {
    s.action.reset().play();
    s.mixer.setTime(Math.min(t, s.action.getClip().duration));
  }
}

function chooseAnimation(i) {
  state.anim = i;
  let duration = 0;
  for (const s of sides) {
    s.mixer.stopAllAction();
    const clip = s.gltf.animations[i];
    s.action = clip ? s.mixer.clipAction(clip) : null;
    if (s.action) {
      s.action.setLoop(THREE.LoopOnce, 1);
      s.action.clampWhenFinished = true;
      duration = Math.max(duration, clip.duration);
    }
  }
  state.frames = Math.max(1, Math.round(duration * FPS) + 1);
  scrub.max = state.frames - 1;
  nodeMenu.innerHTML = '';
  const seen = new Set();
  for (const s of sides) {
    for (const c of s.d.channels) {
      if (c.animation !== i || seen.has(c.node)) continue;
      seen.add(c.node);
      el('option', { value: c.node, textContent: c.node_name || 'node ' + c.node }, nodeMenu);
    }
  }
  chooseNode(seen.size ? Number(nodeMenu.value) : null);
}

// The chosen node's channel (analysis) on one side, if it has one.
function channel(s) {
  return s.d.channels.find((c) => c.animation === state.anim && c.node === state.node) || null;
}

// Ghosts at every frame: translucent copies of the node's own meshes, placed by the node's world
// matrix at that frame. A skinned character gets onion skins of its own: its skeleton as lines at
// every frame (coloured from the first frame to the last) and its skinned meshes, deformed on
// the CPU (SkinnedMesh.boneTransform), at the key poses; both within fixed budgets.
const MAX_MESH_GHOSTS = 240;
const MAX_BONE_SEGMENTS = 60000; // skeleton lines over all frames; beyond, every n-th frame
const MAX_SKIN_VERTICES = 300000; // skinned-mesh ghosts over all key poses; beyond, fewer poses

function isAncestor(a, b) {
  for (let o = b; o; o = o.parent) if (o === a) return true;
  return false;
}

// The skinned meshes the node moves or belongs to: it is one of their joints, an ancestor of
// one (an armature root), or of the mesh itself.
function skinsOf(s, node) {
  const skins = [];
  s.root.traverse((o) => {
    if (!o.isSkinnedMesh) return;
    const bones = o.skeleton.bones;
    if (isAncestor(node, o) || bones.includes(node) || bones.some((b) => isAncestor(node, b))) skins.push(o);
  });
  return skins;
}

// Frames 0, n, 2n, ... (and the last) such that `per` items each fit in `budget`.
function strideFrames(frames, per, budget) {
  const n = Math.max(1, Math.ceil((frames * per) / budget));
  const list = [];
  for (let f = 0; f < frames; f += n) list.push(f);
  if (list[list.length - 1] !== frames - 1) list.push(frames - 1);
  return { list, n };
}

function skeletonGhosts(s, skins) {
  const bones = [...new Set(skins.flatMap((m) => m.skeleton.bones))];
  const set = new Set(bones);
  const linked = bones.filter((b) => b.parent && set.has(b.parent));
  if (!linked.length) return;
  const { list, n } = strideFrames(state.frames, linked.length, MAX_BONE_SEGMENTS);
  if (n > 1) s.notes.push(`skeleton ghosts every ${n} frames`);
  const pos = new Float32Array(list.length * linked.length * 6);
  const col = new Float32Array(pos.length);
  const c = new THREE.Color(), a = new THREE.Vector3(), b = new THREE.Vector3();
  let i = 0;
  list.forEach((f, j) => {
    pose(s, f / FPS);
    for (const bone of bones) bone.updateWorldMatrix(true, false);
    c.setHSL(0.6 - 0.45 * (j / Math.max(1, list.length - 1)), 0.9, 0.6);
    for (const bone of linked) {
      a.setFromMatrixPosition(bone.parent.matrixWorld);
      b.setFromMatrixPosition(bone.matrixWorld);
      pos.set([a.x, a.y, a.z, b.x, b.y, b.z], i);
      col.set([c.r, c.g, c.b, c.r, c.g, c.b], i);
      i += 6;
    }
  });
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  g.setAttribute('color', new THREE.BufferAttribute(col, 3));
  const m = new THREE.LineBasicMaterial({ vertexColors: true, depthTest: false, transparent: true, opacity: 0.45 });
  const lines = new THREE.LineSegments(g, m);
  lines.name = 'skeleton ghosts';
  s.overlay.add(lines);
  s.ghostCount.skeleton = list.length;
}

function skinGhosts(s, skins, times) {
  const verts = skins.reduce((n, m) => n + m.geometry.attributes.position.count, 0);
  if (!verts || !times.length) return;
  const step = Math.max(1, Math.ceil((times.length * verts) / MAX_SKIN_VERTICES));
  if (step > 1) s.notes.push(`skinned-mesh ghosts at every ${step}th key pose`);
  const chosen = times.filter((_, i) => i % step === 0);
  const v = new THREE.Vector3();
  chosen.forEach((t, j) => {
    pose(s, t);
    const hue = 0.6 - 0.45 * (j / Math.max(1, chosen.length - 1));
    const mat = new THREE.MeshBasicMaterial({ color: new THREE.Color().setHSL(hue, 0.8, 0.6), transparent: true, opacity: 0.16, depthWrite: false });
    for (const m of skins) {
      // updateMatrixWorld also refreshes bindMatrixInverse (bindMode 'attached'), as drawing does
      m.updateWorldMatrix(true, false);
      m.updateMatrixWorld(true);
      for (const bone of m.skeleton.bones) bone.updateWorldMatrix(true, false);
      const src = m.geometry.attributes.position;
      const out = new Float32Array(src.count * 3);
      for (let k = 0; k < src.count; k++) {
        m.boneTransform(k, v.fromBufferAttribute(src, k)).applyMatrix4(m.matrixWorld);
        out[3 * k] = v.x; out[3 * k + 1] = v.y; out[3 * k + 2] = v.z;
      }
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(out, 3));
      if (m.geometry.index) g.setIndex(m.geometry.index);
      g.groups = m.geometry.groups;
      const ghost = new THREE.Mesh(g, mat);
      ghost.name = 'skin ghost';
      s.overlay.add(ghost);
    }
  });
  s.ghostCount.skin = chosen.length;
}

function buildOverlay(s) {
  s.overlay.clear();
  s.track = [];
  s.notes = [];
  s.ghostCount = { mesh: 0, skeleton: 0, skin: 0 };
  const node = s.nodes.get(state.node);
  if (!node) return;
  const meshes = [];
  node.traverse((o) => {
    if (o.isMesh && !o.isSkinnedMesh && (o === node || o.parent === node)) meshes.push(o);
  });
  const useMeshes = meshes.length > 0 && state.frames <= MAX_MESH_GHOSTS;
  const ghostMat = new THREE.MeshBasicMaterial({ color: 0x8fb8ff, transparent: true, opacity: 0.12, depthWrite: false });
  // unit spheres, scaled once the cameras frame the path (sizeMarkers)
  const dot = new THREE.SphereGeometry(1, 8, 6);
  // dots, path and key poses are drawn over the meshes: a hip or a hand is inside the body
  const dotMat = new THREE.MeshBasicMaterial({ color: 0x8fb8ff, depthTest: false, transparent: true, opacity: 0.85 });
  const points = [];
  for (let f = 0; f < state.frames; f++) {
    pose(s, f / FPS);
    node.updateWorldMatrix(true, useMeshes);
    const p = node.getWorldPosition(new THREE.Vector3());
    points.push(p);
    s.track.push(p);
    if (useMeshes) {
      for (const m of meshes) {
        const g = new THREE.Mesh(m.geometry, ghostMat);
        g.matrixAutoUpdate = false;
        g.matrix.copy(m.matrixWorld);
        g.name = 'mesh ghost';
        s.overlay.add(g);
      }
      s.ghostCount.mesh++;
    }
    const d = new THREE.Mesh(dot, dotMat);
    d.position.copy(p);
    d.userData.radius = 0.006;
    s.overlay.add(d);
  }
  s.overlay.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(points), new THREE.LineBasicMaterial({ color: 0xffffff, depthTest: false, transparent: true })));
  const c = channel(s);
  const skins = skinsOf(s, node);
  if (skins.length) {
    skeletonGhosts(s, skins);
    skinGhosts(s, skins, c ? c.key_frames : []);
  }
  const key = new THREE.SphereGeometry(1, 12, 8);
  const keyMat = new THREE.MeshBasicMaterial({ color: 0xffc040, depthTest: false, transparent: true });
  for (const t of c ? c.key_frames : []) {
    pose(s, t);
    const k = new THREE.Mesh(key, keyMat);
    node.updateWorldMatrix(true, false);
    k.position.copy(node.getWorldPosition(new THREE.Vector3()));
    k.userData.radius = 0.014;
    s.overlay.add(k);
  }
}

// One camera for both sides, framing the scene at frame 0 and the chosen node's path.
function frameCameras() {
  const box = new THREE.Box3();
  for (const s of sides) {
    pose(s, 0);
    s.root.updateMatrixWorld(true);
    box.expandByObject(s.root);
    for (const p of s.track) box.expandByPoint(p);
  }
  if (box.isEmpty()) box.set(new THREE.Vector3(-1, -1, -1), new THREE.Vector3(1, 1, 1));
  const centre = box.getCenter(new THREE.Vector3());
  const size = Math.max(box.getSize(new THREE.Vector3()).length(), 1e-3);
  for (const s of sides) {
    s.camera.position.copy(centre).add(new THREE.Vector3(0.35, 0.3, 1).normalize().multiplyScalar(size * 1.25));
    s.camera.near = size / 200;
    s.camera.far = size * 20;
    s.camera.updateProjectionMatrix();
    s.camera.lookAt(centre);
  }
  return size;
}

function chooseNode(n) {
  state.node = n;
  for (const s of sides) s.overlay.clear();
  for (const s of sides) buildOverlay(s);
  const size = frameCameras();
  // dots and key poses: a fixed fraction of the view, whatever the scene's units
  for (const s of sides) s.overlay.children.forEach((o) => o.userData.radius && o.scale.setScalar(o.userData.radius * size));
  for (const s of sides) describeDeltas(s);
  setFrame(state.frame);
}

function describeDeltas(s) {
  const c = channel(s);
  if (!c) {
    s.deltas.textContent = 'no analyzed translation of this node here' + (s.notes.length ? `\nghosts: ${s.notes.join('; ')}` : '');
    return;
  }
  const rows = c.subsequences.map((q) => {
    const d = q.measured_accel === null ? '   -  ' : (q.measured_accel >= 0 ? '+' : '') + q.measured_accel.toFixed(3);
    return `${q.start.toFixed(3)}–${q.end.toFixed(3)} s  ${q.frames.toFixed(1)} frames  Δ ${d}  ${q.category}`;
  });
  const ghosts = s.notes.length ? `\nghosts: ${s.notes.join('; ')}` : '';
  s.deltas.textContent = `key-frames: ${c.keys_from}\n` + rows.join('\n') + ghosts;
}

// ---- charts: speed over time (key-frames as lines, Δ per subsequence) and the spacing chart --

function drawChart(s) {
  const g = s.chart.getContext('2d');
  const W = s.chart.width, H = s.chart.height, top = 130;
  g.fillStyle = '#181a1d';
  g.fillRect(0, 0, W, H);
  const c = channel(s);
  if (!c || c.times.length < 2) return;
  const t0 = c.times[0], t1 = c.times[c.times.length - 1], span = Math.max(t1 - t0, 1e-9);
  const x = (t) => 30 + ((t - t0) / span) * (W - 45);
  const speeds = [];
  for (let i = 1; i < c.times.length; i++) speeds.push((c.arclen[i] - c.arclen[i - 1]) / Math.max(c.times[i] - c.times[i - 1], 1e-9));
  const vmax = Math.max(1e-9, ...speeds);
  const y = (v) => top - 12 - (v / vmax) * (top - 30);
  g.strokeStyle = '#555';
  g.fillStyle = '#ccc';
  g.font = '11px sans-serif';
  g.fillText('speed', 2, 12);
  for (const k of c.key_frames) {
    g.beginPath(); g.moveTo(x(k), 16); g.lineTo(x(k), top - 12); g.stroke();
  }
  g.strokeStyle = '#6fa8ff';
  g.beginPath();
  speeds.forEach((v, i) => {
    const tm = (c.times[i] + c.times[i + 1]) / 2;
    i ? g.lineTo(x(tm), y(v)) : g.moveTo(x(tm), y(v));
  });
  g.stroke();
  g.fillStyle = '#ffc040';
  for (const q of c.subsequences) {
    if (q.measured_accel !== null) g.fillText('Δ ' + q.measured_accel.toFixed(2), x((q.start + q.end) / 2) - 18, 26);
  }
  // spacing chart: arc length along the bar, a tick per frame, tall ticks at key-frames
  const L = Math.max(c.arclen[c.arclen.length - 1], 1e-12);
  const sx = (w) => 30 + (w / L) * (W - 45);
  const yb = top + 40;
  g.fillStyle = '#ccc';
  g.fillText('spacing', 2, top + 10);
  g.strokeStyle = '#aaa';
  g.beginPath(); g.moveTo(sx(0), yb); g.lineTo(sx(L), yb); g.stroke();
  const keyTimes = new Set(c.key_frames.map((k) => k.toFixed(5)));
  for (let i = 0; i < c.times.length; i++) {
    const k = keyTimes.has(c.times[i].toFixed(5));
    g.strokeStyle = k ? '#ffc040' : '#6fa8ff';
    g.beginPath(); g.moveTo(sx(c.arclen[i]), yb - (k ? 16 : 7)); g.lineTo(sx(c.arclen[i]), yb + (k ? 16 : 7)); g.stroke();
  }
  // the current frame: a cursor on the speed graph, a marker on the spacing chart
  const t = Math.min(state.frame / FPS, t1);
  let w = c.arclen[0];
  for (let i = 1; i < c.times.length && c.times[i - 1] <= t; i++) {
    const u = Math.min(1, (t - c.times[i - 1]) / Math.max(c.times[i] - c.times[i - 1], 1e-12));
    w = c.arclen[i - 1] + u * (c.arclen[i] - c.arclen[i - 1]);
  }
  g.strokeStyle = '#ff5050';
  g.beginPath(); g.moveTo(x(Math.max(t, t0)), 16); g.lineTo(x(Math.max(t, t0)), top - 12); g.stroke();
  g.fillStyle = '#ff5050';
  g.beginPath(); g.arc(sx(w), yb, 4, 0, 2 * Math.PI); g.fill();
}

// ---- the clock -------------------------------------------------------------------------------

function setFrame(k) {
  state.frame = Math.max(0, Math.min(state.frames - 1, Math.round(k)));
  scrub.value = state.frame;
  const t = state.frame / FPS;
  label.textContent = `frame ${state.frame} / ${state.frames - 1}   t = ${t.toFixed(3)} s   ${FPS} fps`;
  for (const s of sides) {
    pose(s, t);
    s.renderer.render(s.scene, s.camera);
    drawChart(s);
  }
}

let playStart = 0, playFrom = 0;
function tick(now) {
  if (!state.playing) return;
  const k = playFrom + Math.floor(((now - playStart) / 1000) * FPS);
  if (k !== state.frame) setFrame(k % state.frames);
  requestAnimationFrame(tick);
}

function setPlaying(on) {
  state.playing = on;
  playBtn.textContent = on ? 'pause' : 'play';
  if (on) {
    playStart = performance.now();
    playFrom = state.frame;
    requestAnimationFrame(tick);
  }
}

playBtn.onclick = () => setPlaying(!state.playing);
prevBtn.onclick = () => { setPlaying(false); setFrame(state.frame - 1); };
nextBtn.onclick = () => { setPlaying(false); setFrame(state.frame + 1); };
scrub.oninput = () => { setPlaying(false); setFrame(Number(scrub.value)); };
animMenu.onchange = () => chooseAnimation(Number(animMenu.value));
nodeMenu.onchange = () => chooseNode(Number(nodeMenu.value));
document.addEventListener('keydown', (e) => {
  if (e.key === 'ArrowLeft') prevBtn.onclick();
  else if (e.key === 'ArrowRight') nextBtn.onclick();
  else if (e.key === ' ') { e.preventDefault(); playBtn.onclick(); }
});

// ---- the test hook -----------------------------------------------------------------------------

window.preview = {
  state,
  setFrame,
  play: () => setPlaying(true),
  pause: () => setPlaying(false),
  // a node's local translation and world position on side i, as the scene holds them now
  nodePosition(i, n) {
    const o = sides[i].nodes.get(n);
    return o ? o.position.toArray() : null;
  },
  nodeWorld(i, n) {
    const o = sides[i].nodes.get(n);
    return o ? o.getWorldPosition(new THREE.Vector3()).toArray() : null;
  },
  // the node's world position projected to canvas pixels on side i
  nodePixel(i, n) {
    const s = sides[i];
    const p = s.nodes.get(n).getWorldPosition(new THREE.Vector3()).project(s.camera);
    return [((p.x + 1) / 2) * s.renderer.domElement.width, ((1 - p.y) / 2) * s.renderer.domElement.height];
  },
  // What the overlay holds on side i: ghost counts by kind.
  ghosts: (i) => ({ ...sides[i].ghostCount }),
  // The picking render of side i: only node n's own meshes, flat magenta on black, nothing else
  // drawn (no ghosts, no ground, no lights); the canvas as a PNG data URL, with the camera's
  // matrices (column-major) and the canvas size, so that a test can project the file's position
  // itself and find where the node is drawn. The view is redrawn as it was afterwards.
  pick(i, n) {
    const s = sides[i], node = s.nodes.get(n);
    const own = new Set();
    node.traverse((o) => { if (o.isMesh && (o === node || o.parent === node)) own.add(o); });
    const hidden = [];
    s.scene.traverse((o) => {
      if ((o.isMesh || o.isLine || o.isPoints || o.isSprite) && !own.has(o) && o.visible) { o.visible = false; hidden.push(o); }
    });
    const background = s.scene.background;
    s.scene.background = new THREE.Color(0x000000);
    s.scene.overrideMaterial = new THREE.MeshBasicMaterial({ color: 0xff00ff });
    s.renderer.render(s.scene, s.camera);
    const png = s.renderer.domElement.toDataURL('image/png');
    s.scene.overrideMaterial = null;
    s.scene.background = background;
    hidden.forEach((o) => { o.visible = true; });
    s.renderer.render(s.scene, s.camera);
    const c = s.renderer.domElement;
    return { png, width: c.width, height: c.height, projection: s.camera.projectionMatrix.toArray(), view: s.camera.matrixWorldInverse.toArray() };
  },
  actionTimes: () => sides.map((s) => (s.action ? s.action.time : null)),
};

Promise.all(DATA.sides.map((d) => parseGlb(d.glb)))
  .then((list) => {
    mark('parsed');
    problem.textContent = leftOutLine(list);
    state.leftOut = list.map((gltf) => gltf.leftOut.channels);
    if (list.some((gltf) => gltf.leftOut.sceneAdded)) {
      notes.textContent = [...DATA.notes, 'the file has no scene: its root nodes are shown'].join('; ');
    }
    list.forEach((gltf, i) => sides.push(makeSide(DATA.sides[i], gltf)));
    const anims = sides[0].gltf.animations;
    anims.forEach((a, i) => el('option', { value: i, textContent: a.name || 'animation ' + i }, animMenu));
    chooseAnimation(0);
    state.loadMs = performance.now(); // from navigation to ready (reported by scripts/preview-large)
    state.ready = true;
  })
  .catch((e) => {
    state.errors.push(String(e));
    problem.textContent = `the viewer (three.js r${THREE.REVISION}) cannot show the files: ${e}`;
    console.error('preview: cannot load the files:', e);
  });
