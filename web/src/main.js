// The operator station (docs/serve.md): follows one proposal of `spots-cli serve` live, draws
// its scene, the tested candidates and the returned poses with three.js, and lets the operator
// re-rank the poses with an instruction and confirm one of them.
//
// Everything the page shows comes from the proposal's state, which arrives by server-sent
// events (`state`, and `progress` while the physics runs) and once by GET at the start. Every
// tab watching a proposal applies the same states in revision order, so they agree; only the
// selection (which pose the operator is about to confirm) is local to a tab.

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

// ---------------------------------------------------------------------------------------------
// The URL fragment: `#id=p3&token=abc` (the fragment never reaches the server).

const fragment = new URLSearchParams(location.hash.replace(/^#/, ''));
const token = fragment.get('token') || null;
let proposalId = fragment.get('id') || null;

// A new fragment is a new proposal (or token): start over.
window.addEventListener('hashchange', () => location.reload());

// ---------------------------------------------------------------------------------------------
// The API.

/** An error answer of the API: `{"error": {"code", "field", "message"}}` and its HTTP status. */
class ApiError extends Error {
  constructor(status, body) {
    const e = body && body.error ? body.error : null;
    super(e ? e.message : `HTTP ${status}`);
    this.status = status;
    this.code = e ? e.code : null;
  }
}

/** Sends one request to `v1/...` (same origin, beside the page), with the token if there is one. */
async function api(path, { method = 'GET', body } = {}) {
  const headers = { Accept: 'application/json' };
  if (token) headers.Authorization = `Bearer ${token}`;
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const res = await fetch(path, {
    method,
    headers,
    body: body === undefined ? undefined : JSON.stringify(body),
    cache: 'no-store',
  });
  const text = await res.text();
  let data = null;
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = null;
    }
  }
  if (!res.ok) throw new ApiError(res.status, data);
  return data;
}

// Relative to the page, so that a server behind a reverse proxy's path prefix works too.
const proposalPath = (suffix = '') => `v1/proposals/${encodeURIComponent(proposalId)}${suffix}`;

// ---------------------------------------------------------------------------------------------
// The page's elements.

const $ = (id) => document.getElementById(id);
const ui = {
  proposal: $('proposal'),
  statusWord: $('status-word'),
  progressText: $('progress-text'),
  progress: $('progress'),
  message: $('message'),
  poses: $('poses'),
  details: $('details'),
  confirm: $('confirm'),
  chosen: $('chosen'),
  form: $('instruction-form'),
  instruction: $('instruction'),
  apply: $('apply-instruction'),
  notice: $('notice'),
  view: $('view'),
  tooltip: $('tooltip'),
  resetView: $('reset-view'),
};

/** Shows a transient problem (a refused request, a lost connection); null hides it. */
function notice(text) {
  ui.notice.hidden = !text;
  ui.notice.textContent = text || '';
}

/** Shows the proposal's outcome (no stable placement, the error); null hides it. */
function message(text, isError = false) {
  ui.message.hidden = !text;
  ui.message.textContent = text || '';
  ui.message.classList.toggle('error', isError);
}

// ---------------------------------------------------------------------------------------------
// The 3D view. World z up, metres.

const COLORS = {
  background: 0x1e2329,
  fixed: 0x9ea4aa,
  loose: 0xd2b48c,
  ghost: 0x4fc3f7,
  hovered: 0xb3e5fc,
  selected: 0xf08c00,
  chosen: 0x40c057,
  unstable: 0xc87070,
};

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
ui.view.prepend(renderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(COLORS.background);

const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
camera.up.set(0, 0, 1); // before OrbitControls, which orbits about camera.up
camera.position.set(1.2, -2.0, 1.4);

const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0, 0.5);
controls.update();

// Lights: a sky/ground fill (its axis is its position: +z) and a key light.
const hemi = new THREE.HemisphereLight(0xffffff, 0x50555a, 1.6);
hemi.position.set(0, 0, 1);
scene.add(hemi);
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(1.5, -2.5, 4);
scene.add(sun);
scene.add(new THREE.AxesHelper(0.1));

let ghosts = []; // [{group, material, meshes, label}], by index into result.candidates
const bodiesGroup = new THREE.Group(); // the scene's bodies (fixed grey, loose tan)
const candidatesGroup = new THREE.Group(); // the tested candidates, as points
const ghostsGroup = new THREE.Group(); // the returned poses, as translucent copies of the target
scene.add(bodiesGroup, candidatesGroup, ghostsGroup);

// Renders on demand: only when something changed.
let renderQueued = false;
function requestRender() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => {
    renderQueued = false;
    renderer.render(scene, camera);
  });
}
controls.addEventListener('change', requestRender);

function resize() {
  const w = Math.max(1, ui.view.clientWidth);
  const h = Math.max(1, ui.view.clientHeight);
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  for (const g of ghosts) sizeLabel(g.label);
  requestRender();
}

const LABEL_PX = 22; // the number labels' size on screen, whatever the zoom

/** Sizes a label sprite (sizeAttenuation off: its scale is in view-height units). */
function sizeLabel(sprite) {
  const h = Math.max(1, ui.view.clientHeight);
  const s = LABEL_PX / ((h / 2) / Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)));
  sprite.scale.set(s, s, 1);
}
new ResizeObserver(resize).observe(ui.view);
resize();

/** One convex part `{"vertices": [[x,y,z]...], "triangles": [[i,j,k]...]}` as flat-shaded geometry. */
function partGeometry(part) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(part.vertices.flat(), 3));
  g.setIndex(part.triangles.flat());
  // Unshared vertices, so that each triangle gets its own (flat) normal: crisp box edges.
  const flat = g.toNonIndexed();
  g.dispose();
  flat.computeVertexNormals();
  flat.computeBoundingBox();
  return flat;
}

/** Frees the GPU resources of everything under `group` and empties it. */
function clearGroup(group, keepGeometry = false) {
  group.traverse((o) => {
    if (!keepGeometry && o.geometry) o.geometry.dispose();
    if (o.material) {
      if (o.material.map) o.material.map.dispose();
      o.material.dispose();
    }
  });
  group.clear();
}

/** A body's world-frame box, for framing the camera. */
function boxOf(object) {
  return new THREE.Box3().setFromObject(object);
}

/** Points the camera at `box` from the front left (-y, +x), above it. */
function frame(box) {
  if (box.isEmpty()) return;
  const center = box.getCenter(new THREE.Vector3());
  const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.05);
  const distance = (radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2))) * 1.05;
  const direction = new THREE.Vector3(0.45, -1, 0.6).normalize();
  camera.position.copy(center).addScaledVector(direction, distance);
  camera.near = distance / 100;
  camera.far = distance * 100;
  camera.updateProjectionMatrix();
  controls.target.copy(center);
  controls.update();
  homeView = { position: camera.position.clone(), target: center.clone() };
  requestRender();
}
let homeView = null;
ui.resetView.addEventListener('click', () => {
  if (!homeView) return;
  camera.position.copy(homeView.position);
  controls.target.copy(homeView.target);
  controls.update();
});

// The scene's geometry (GET .../geometry): drawn once, when the scene is prepared.
let geometry = null;
let targetParts = []; // the target's parts as geometries, shared by every ghost
let geometryRequested = false;

async function loadGeometry(retry = true) {
  if (geometryRequested) return;
  geometryRequested = true;
  for (;;) {
    try {
      geometry = await api(proposalPath('/geometry'));
      break;
    } catch (e) {
      // 404 until the scene is prepared; anything else (a dropped connection) is retried too.
      if (!(e instanceof ApiError && e.status === 404)) console.warn('geometry:', e);
      if (!retry) return;
      await sleep(1000);
    }
  }
  drawBodies();
  showProposal();
  // Now the ghosts can be drawn, if the result came first.
  if (state && state.status === 'done' && state.result) {
    drawResult3d(state.result);
    restyle();
  }
  document.body.dataset.geometry = 'loaded';
}

/** The header's line: which proposal, and which object it places. */
function showProposal() {
  const target = geometry && geometry.target;
  ui.proposal.textContent = target
    ? `proposal ${proposalId} · placing ${target.label || target.name}`
    : `proposal ${proposalId}`;
}

function drawBodies() {
  clearGroup(bodiesGroup);
  const framed = new THREE.Box3();
  const all = new THREE.Box3();
  (geometry.bodies || []).forEach((body, i) => {
    const group = new THREE.Group();
    group.name = body.name;
    // Slightly different shades, so neighbouring bodies can be told apart.
    const color = new THREE.Color(body.kind === 'loose' ? COLORS.loose : COLORS.fixed);
    color.offsetHSL(0, 0, ((i % 5) - 2) * 0.03);
    const material = new THREE.MeshStandardMaterial({
      color,
      roughness: 0.85,
      metalness: 0,
      side: THREE.DoubleSide, // robust to either winding
      polygonOffset: true, // keeps the edge lines on top
      polygonOffsetFactor: 1,
      polygonOffsetUnits: 1,
    });
    const edgeMaterial = new THREE.LineBasicMaterial({ color: 0x2b3036, transparent: true, opacity: 0.5 });
    for (const part of body.parts || []) {
      const g = partGeometry(part);
      const mesh = new THREE.Mesh(g, material);
      mesh.userData.body = body;
      group.add(mesh);
      group.add(new THREE.LineSegments(new THREE.EdgesGeometry(g, 20), edgeMaterial));
    }
    bodiesGroup.add(group);
    const box = boxOf(group);
    all.union(box);
    // Ground planes (wide and flat) would make everything else tiny: not framed.
    const size = box.getSize(new THREE.Vector3());
    if (!(size.z < 0.1 * Math.max(size.x, size.y) && Math.max(size.x, size.y) > 1.5)) framed.union(box);
  });
  for (const g of targetParts) g.dispose();
  targetParts = ((geometry.target && geometry.target.parts) || []).map(partGeometry);
  if (!framedResult) frame(framed.isEmpty() ? all : framed);
  requestRender();
}

// ---------------------------------------------------------------------------------------------
// The result: candidates as points, returned poses as ghosts, and the list.

/** A heat colour for t in [0, 1]: purple, red, orange, yellow. */
function heat(t) {
  const stops = [
    [0.35, 0.06, 0.55],
    [0.91, 0.15, 0.12],
    [1.0, 0.55, 0.1],
    [1.0, 0.9, 0.3],
  ];
  const x = Math.min(Math.max(t, 0), 1) * (stops.length - 1);
  const i = Math.min(Math.floor(x), stops.length - 2);
  const f = x - i;
  const [a, b] = [stops[i], stops[i + 1]];
  return new THREE.Color().setRGB(
    a[0] + (b[0] - a[0]) * f,
    a[1] + (b[1] - a[1]) * f,
    a[2] + (b[2] - a[2]) * f,
    THREE.SRGBColorSpace,
  );
}

/** A round point sprite (points are squares otherwise). */
const discTexture = (() => {
  const c = document.createElement('canvas');
  c.width = c.height = 64;
  const g = c.getContext('2d');
  g.beginPath();
  g.arc(32, 32, 30, 0, 2 * Math.PI);
  g.fillStyle = '#fff';
  g.fill();
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
})();

/** Where a tested candidate is drawn: its point on the support (slightly above), else its start. */
function candidatePoint(t) {
  if (Array.isArray(t.point)) return [t.point[0], t.point[1], t.point[2] + 0.003];
  return t.start.position;
}

function drawCandidates(result) {
  clearGroup(candidatesGroup);
  const tested = (result.tested || []).filter((t) => t.start && t.end !== 'skipped');
  const stable = tested.filter((t) => t.stable);
  const unstable = tested.filter((t) => !t.stable);
  const maxDensity = Math.max(0, ...stable.map((t) => t.density || 0));

  if (stable.length) {
    const positions = stable.flatMap(candidatePoint);
    const colors = stable.flatMap((t) => heat(maxDensity > 0 ? (t.density || 0) / maxDensity : 1).toArray());
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
    const m = new THREE.PointsMaterial({ size: 0.016, vertexColors: true, map: discTexture, alphaTest: 0.5 });
    candidatesGroup.add(new THREE.Points(g, m));
  }
  if (unstable.length) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(unstable.flatMap(candidatePoint), 3));
    const m = new THREE.PointsMaterial({
      size: 0.01,
      color: COLORS.unstable,
      map: discTexture,
      transparent: true,
      opacity: 0.35,
      depthWrite: false,
    });
    candidatesGroup.add(new THREE.Points(g, m));
  }
}

/** A number label: a sprite with a canvas texture, always drawn on top. */
function labelSprite(n) {
  const c = document.createElement('canvas');
  c.width = c.height = 64;
  const g = c.getContext('2d');
  g.beginPath();
  g.arc(32, 32, 28, 0, 2 * Math.PI);
  g.fillStyle = 'rgba(20, 24, 28, 0.85)';
  g.fill();
  g.lineWidth = 4;
  g.strokeStyle = '#ffffff';
  g.stroke();
  g.fillStyle = '#ffffff';
  g.font = 'bold 32px system-ui, sans-serif';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  g.fillText(String(n), 32, 34);
  const texture = new THREE.CanvasTexture(c);
  texture.colorSpace = THREE.SRGBColorSpace;
  const material = new THREE.SpriteMaterial({ map: texture, depthTest: false, transparent: true, sizeAttenuation: false });
  const sprite = new THREE.Sprite(material);
  sprite.renderOrder = 10;
  return sprite;
}

/** One ghost per returned pose: the target's parts at that pose, and its number. */
function drawGhosts(result) {
  clearGroup(ghostsGroup, true);
  ghosts = [];
  if (!targetParts.length) return;
  const size = new THREE.Box3();
  for (const g of targetParts) size.union(g.boundingBox);
  const extent = Math.max(size.getSize(new THREE.Vector3()).length(), 0.02);
  result.candidates.forEach((c, i) => {
    const group = new THREE.Group();
    const [qw, qx, qy, qz] = c.quaternion; // the API's order is [w, x, y, z]
    group.position.set(c.position[0], c.position[1], c.position[2]);
    group.quaternion.set(qx, qy, qz, qw); // three.js takes (x, y, z, w)
    const material = new THREE.MeshStandardMaterial({
      color: COLORS.ghost,
      transparent: true,
      opacity: 0.45,
      depthWrite: false,
      side: THREE.DoubleSide,
    });
    const meshes = targetParts.map((g) => {
      const mesh = new THREE.Mesh(g, material);
      mesh.userData.index = i;
      mesh.renderOrder = 5;
      group.add(mesh);
      return mesh;
    });
    ghostsGroup.add(group);
    // The label floats above the ghost's top, in world z.
    group.updateMatrixWorld(true);
    const top = boxOf(group);
    const label = labelSprite(i + 1);
    label.position.set((top.min.x + top.max.x) / 2, (top.min.y + top.max.y) / 2, top.max.z + extent * 0.5);
    sizeLabel(label);
    label.userData.index = i;
    ghostsGroup.add(label);
    ghosts.push({ group, material, meshes, label });
  });
}

// ---------------------------------------------------------------------------------------------
// The returned poses' details.

const fmt = (x, digits = 3) => (typeof x === 'number' && Number.isFinite(x) ? x.toFixed(digits) : '–');

/** The receptacle of a returned pose: the reasoner's choice when it scored 1, else its support. */
function receptacleOf(result, c) {
  if (c.reasonableness === 1 && result.reasoning && result.reasoning.chosen) return result.reasoning.chosen;
  const t = testedOf(result, c);
  return t ? t.support : null;
}

/** The tested candidate a returned pose came from (`tested[c.index]`). */
function testedOf(result, c) {
  const tested = result.tested || [];
  const t = tested[c.index];
  return t && t.index === c.index ? t : tested.find((x) => x.index === c.index) || t || null;
}

/** The reasoner's rationale for the receptacle of a pose. */
function rationaleOf(result, receptacle) {
  const r = result.reasoning;
  if (!r) return null;
  const ranked = (r.ranking || []).find((x) => x.name === receptacle);
  if (ranked && ranked.rationale) return ranked.rationale;
  return r.rationale || null;
}

/** The details of pose `i` as a definition list (text only: the rationale may come from an LLM). */
function detailsOf(i) {
  const result = state.result;
  const c = result.candidates[i];
  const receptacle = receptacleOf(result, c);
  const rows = [
    ['receptacle', receptacle || '–'],
    ['margin', fmt(c.stability)],
    ['density', fmt(c.density, 1)],
    ['reasonableness', fmt(c.reasonableness, 2)],
    ['orientation', `${c.orientation ?? '–'}, yaw ${fmt(c.yaw_deg, 0)}°`],
    ['position', c.position.map((x) => fmt(x)).join(', ') + ' m'],
    ['quaternion', c.quaternion.map((x) => fmt(x)).join(', ') + ' (wxyz)'],
    ['rationale', rationaleOf(result, receptacle) || '–'],
  ];
  const root = document.createElement('div');
  const title = document.createElement('strong');
  title.textContent = `#${i + 1}`;
  root.append(title);
  const dl = document.createElement('dl');
  for (const [k, v] of rows) {
    const dt = document.createElement('dt');
    dt.textContent = k;
    const dd = document.createElement('dd');
    dd.textContent = v;
    dl.append(dt, dd);
  }
  root.append(dl);
  return root;
}

/** A one-line summary of pose `i`, for the tooltip over the 3D view. */
function summaryOf(i) {
  const result = state.result;
  const c = result.candidates[i];
  const root = document.createElement('div');
  const title = document.createElement('strong');
  title.textContent = `#${i + 1} ${receptacleOf(result, c) || ''}`;
  const figures = document.createElement('div');
  figures.textContent = `margin ${fmt(c.stability)} · density ${fmt(c.density, 1)}`;
  root.append(title, figures);
  if (!locked()) {
    const hint = document.createElement('div');
    hint.className = 'hint';
    hint.textContent = 'click to select';
    root.append(hint);
  }
  return root;
}

function drawList(result) {
  ui.poses.replaceChildren();
  result.candidates.forEach((c, i) => {
    const receptacle = receptacleOf(result, c);
    const li = document.createElement('li');
    li.dataset.index = String(i);
    const num = document.createElement('span');
    num.className = 'num';
    num.textContent = String(i + 1);
    const body = document.createElement('div');
    body.className = 'body';
    const line = document.createElement('div');
    const name = document.createElement('span');
    name.className = 'receptacle';
    name.textContent = receptacle || '(no receptacle)';
    const figures = document.createElement('span');
    figures.className = 'figures';
    figures.textContent = ` · margin ${fmt(c.stability)} · density ${fmt(c.density, 1)}`;
    line.append(name, figures);
    const why = document.createElement('div');
    why.className = 'why';
    why.textContent = rationaleOf(result, receptacle) || '';
    body.append(line, why);
    li.append(num, body);
    li.addEventListener('mouseenter', () => setHovered(i));
    li.addEventListener('mouseleave', () => setHovered(null));
    li.addEventListener('click', () => select(i));
    ui.poses.append(li);
  });
}

// ---------------------------------------------------------------------------------------------
// Hover, selection and the choice.

let hovered = null; // index into result.candidates, or null
let selected = null;

const candidates = () => (state && state.status === 'done' && state.result ? state.result.candidates : []);
const locked = () => isGone || !state || state.status !== 'done' || state.choice != null;

function setHovered(i) {
  if (hovered === i) return;
  hovered = i;
  restyle();
}

function select(i) {
  if (locked() || i == null || i < 0 || i >= candidates().length) return;
  selected = i;
  restyle();
}

/** The choice's index, when it is one of the returned poses. */
function chosenIndex() {
  const choice = state && state.choice;
  return choice && choice.source === 'candidate' && Number.isInteger(choice.index) ? choice.index : null;
}

/** Brings the list, the ghosts, the details and the buttons up to date with hover and selection. */
function restyle() {
  const chosen = chosenIndex();
  for (const li of ui.poses.children) {
    const i = Number(li.dataset.index);
    li.classList.toggle('hovered', i === hovered);
    li.classList.toggle('selected', i === selected && chosen == null);
    li.classList.toggle('chosen', i === chosen);
  }
  ui.poses.classList.toggle('locked', locked());
  ghosts.forEach((g, i) => {
    const color =
      i === chosen
        ? COLORS.chosen
        : i === selected && chosen == null
          ? COLORS.selected
          : i === hovered
            ? COLORS.hovered
            : COLORS.ghost;
    g.material.color.set(color);
    g.material.opacity = i === hovered || i === selected || i === chosen ? 0.75 : 0.4;
    // Once chosen, the other poses' numbers fade.
    g.label.material.opacity = chosen != null && i !== chosen ? 0.35 : 1;
  });
  const shown = hovered ?? selected ?? chosen;
  if (shown != null && shown < candidates().length) {
    ui.details.replaceChildren(detailsOf(shown));
  } else {
    const hint = document.createElement('span');
    hint.className = 'hint';
    hint.textContent = candidates().length ? 'Hover a pose for its details.' : '';
    ui.details.replaceChildren(hint);
  }
  ui.confirm.disabled = locked() || selected == null || confirming;
  ui.confirm.textContent = selected != null && !locked() ? `Confirm #${selected + 1}` : 'Confirm';
  requestRender();
}

let confirming = false;
async function confirm() {
  if (locked() || selected == null || confirming) return;
  confirming = true;
  restyle();
  try {
    // The revision this list was drawn at: a re-ranking from another tab since then makes the
    // server refuse the index (409) instead of choosing another pose than the one shown.
    await api(proposalPath('/choice'), {
      method: 'POST',
      body: { index: selected, revision: state.revision },
    });
    notice(null);
    // The new state also arrives by SSE; fetch it too, so this tab never waits on the stream.
    applyState(await api(proposalPath()));
  } catch (e) {
    notice(`Confirm failed: ${e.message}`);
  } finally {
    confirming = false;
    restyle();
  }
}
ui.confirm.addEventListener('click', confirm);

document.addEventListener('keydown', (e) => {
  const t = e.target;
  // Typing, and Enter on a focused button (which presses that button), are not shortcuts.
  const typing = t instanceof HTMLInputElement || t instanceof HTMLTextAreaElement || t instanceof HTMLButtonElement;
  if (typing || e.ctrlKey || e.metaKey || e.altKey) return;
  if (/^[1-9]$/.test(e.key)) {
    select(Number(e.key) - 1);
  } else if (e.key === 'Enter') {
    e.preventDefault();
    confirm();
  } else if (e.key === 'Escape') {
    selected = null;
    restyle();
  }
});

// Hovering and clicking the ghosts (and their labels) in the 3D view.
const raycaster = new THREE.Raycaster();
const pointer = new THREE.Vector2();
let pressedAt = null;

function ghostAt(event) {
  const rect = renderer.domElement.getBoundingClientRect();
  pointer.set(((event.clientX - rect.left) / rect.width) * 2 - 1, -((event.clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(pointer, camera);
  const hit = raycaster.intersectObjects(ghostsGroup.children, true).find((h) => h.object.userData.index != null);
  return hit ? hit.object.userData.index : null;
}

renderer.domElement.addEventListener('pointermove', (e) => {
  if (pressedAt) return; // orbiting
  const i = ghostAt(e);
  setHovered(i);
  renderer.domElement.style.cursor = i != null && !locked() ? 'pointer' : '';
  if (i != null) {
    const rect = ui.view.getBoundingClientRect();
    ui.tooltip.replaceChildren(summaryOf(i));
    ui.tooltip.style.left = `${Math.min(e.clientX - rect.left + 14, rect.width - 240)}px`;
    const row = ui.poses.querySelector(`li[data-index="${i}"]`);
    if (row) row.scrollIntoView({ block: 'nearest' });
    ui.tooltip.style.top = `${e.clientY - rect.top + 14}px`;
    ui.tooltip.hidden = false;
  } else {
    ui.tooltip.hidden = true;
  }
});
renderer.domElement.addEventListener('pointerleave', () => {
  ui.tooltip.hidden = true;
  setHovered(null);
});
renderer.domElement.addEventListener('pointerdown', (e) => {
  pressedAt = { x: e.clientX, y: e.clientY };
  ui.tooltip.hidden = true;
});
renderer.domElement.addEventListener('pointerup', (e) => {
  const p = pressedAt;
  pressedAt = null;
  // A click, not a drag: select the ghost under the pointer.
  if (p && Math.hypot(e.clientX - p.x, e.clientY - p.y) < 5 && e.button === 0) {
    const i = ghostAt(e);
    if (i != null) select(i);
  }
});

// ---------------------------------------------------------------------------------------------
// The instruction.

let instructionEdited = false; // the operator typed: keep their text
ui.instruction.addEventListener('input', () => (instructionEdited = true));
ui.form.addEventListener('submit', async (e) => {
  e.preventDefault();
  const instruction = ui.instruction.value.trim();
  if (!instruction || locked()) return;
  ui.apply.disabled = true;
  try {
    const next = await api(proposalPath('/instruction'), { method: 'POST', body: { instruction } });
    notice(null);
    instructionEdited = false;
    if (next && typeof next.revision === 'number') applyState(next);
  } catch (err) {
    notice(`Instruction failed: ${err.message}`);
  } finally {
    ui.apply.disabled = locked();
  }
});

// ---------------------------------------------------------------------------------------------
// Applying a state.

let state = null; // the newest state applied
let shownResultKey = null; // what the list and the ghosts show now
let framedResult = false; // the camera was pointed at the candidates once

/** Draws the result in 3D: the candidates, and the ghosts once the target's geometry is here. */
function drawResult3d(result) {
  drawCandidates(result);
  drawGhosts(result);
  if (!framedResult && geometry) {
    framedResult = true;
    const box = boxOf(candidatesGroup).union(boxOf(ghostsGroup));
    box.expandByScalar(0.05);
    frame(box);
  }
  requestRender();
}

/** Applies a proposal's state; an older revision than the one shown is ignored. */
function applyState(next) {
  if (isGone || (state && next.revision < state.revision)) return;
  state = next;
  const status = next.status;

  ui.statusWord.textContent = status;
  showProgress(next.progress);

  if (status === 'failed') {
    const e = next.error || {};
    message(`Failed: ${e.message || 'unknown error'}${e.field ? ` (${e.field})` : ''}`, true);
  } else if (status === 'cancelled') {
    message('Cancelled', true);
  } else if (status === 'done' && next.result && next.result.candidates.length === 0) {
    message('No stable placement found', false);
  } else {
    message(null);
  }

  if (!geometryRequested) {
    // Prepared once running; a proposal that failed or was cancelled may have got that far.
    if (status === 'running' || status === 'done') loadGeometry();
    else if (status === 'failed' || status === 'cancelled') loadGeometry(false);
  }

  // The list, the points and the ghosts change with the result (a new ranking), not with every
  // revision; the selection is kept while they do not.
  const result = status === 'done' ? next.result : null;
  const key = result ? JSON.stringify([result.candidates, result.reasoning && result.reasoning.chosen]) : null;
  if (key !== shownResultKey) {
    shownResultKey = key;
    selected = null;
    hovered = null;
    if (result) {
      drawList(result);
      drawResult3d(result);
    } else {
      ui.poses.replaceChildren();
      clearGroup(candidatesGroup);
      clearGroup(ghostsGroup, true);
      ghosts = [];
    }
  }

  if (!instructionEdited && document.activeElement !== ui.instruction) ui.instruction.value = next.instruction || '';
  ui.apply.disabled = locked();

  const choice = next.choice;
  if (choice) {
    ui.chosen.hidden = false;
    ui.chosen.textContent =
      choice.source === 'candidate'
        ? `Chosen: #${choice.index + 1}`
        : `Chosen: a nudged pose at ${choice.position.map((x) => fmt(x)).join(', ')}`;
    selected = null;
  } else {
    ui.chosen.hidden = true;
  }
  restyle();

  // Last, so that a watcher (or a test) waiting on them sees everything above done.
  document.body.dataset.revision = String(next.revision);
  document.body.dataset.status = status;
  document.body.dataset.poses = String(result ? result.candidates.length : 0);
}

function showProgress(progress) {
  const running = state && (state.status === 'queued' || state.status === 'running');
  ui.progress.hidden = !running;
  if (!running) {
    const n = state && state.status === 'done' && state.result ? state.result.candidates.length : null;
    ui.progressText.textContent = n == null ? '' : `${n} pose${n === 1 ? '' : 's'}`;
    return;
  }
  if (state.status === 'queued') {
    ui.progressText.textContent = 'waiting for a worker';
    return;
  }
  const p = progress || {};
  // The total is unknown while coarse to fine refines: an indeterminate bar and the counts.
  ui.progressText.textContent = `${p.simulated ?? 0} rollouts · ${p.candidates ?? 0} candidates judged`;
}

// ---------------------------------------------------------------------------------------------
// Following a proposal.

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

let events = null; // the EventSource
function follow() {
  const url = new URL(proposalPath('/events'), location.href);
  if (token) url.searchParams.set('access_token', token);
  events = new EventSource(url);
  events.addEventListener('state', (e) => {
    notice(null);
    applyState(JSON.parse(e.data));
  });
  events.addEventListener('progress', (e) => {
    if (!state || (state.status !== 'running' && state.status !== 'queued')) return;
    state.progress = JSON.parse(e.data);
    showProgress(state.progress);
  });
  // The server's last event when the proposal is deleted or forgotten.
  events.addEventListener('deleted', () => gone());
  events.addEventListener('open', () => notice(null));
  events.addEventListener('error', async () => {
    // EventSource reconnects by itself; say so, and stop when the proposal is gone.
    notice('Connection to the server lost; reconnecting…');
    try {
      applyState(await api(proposalPath()));
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) gone();
    }
  });
}

/** A slow safety net beside the stream: a state it missed (or a `deleted` event lost with a
 * dropped connection) shows within this many milliseconds. */
const RECHECK_MS = 10000;

async function recheck() {
  for (;;) {
    await sleep(RECHECK_MS);
    try {
      applyState(await api(proposalPath()));
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) {
        gone();
        return;
      }
    }
  }
}

let isGone = false;
function gone() {
  isGone = true;
  if (events) events.close();
  ui.statusWord.textContent = 'missing';
  document.body.dataset.status = 'missing';
  message(`No proposal ${proposalId} (it was deleted, or forgotten by the server)`, true);
  ui.apply.disabled = true;
  restyle();
}

/** Without an id: waits for the newest proposal and opens it. */
async function newestProposal() {
  ui.statusWord.textContent = 'waiting';
  document.body.dataset.status = 'waiting';
  message('Waiting for a proposal…');
  for (;;) {
    try {
      const list = await api('v1/proposals');
      const proposals = (list && list.proposals) || [];
      if (proposals.length) {
        // Newest first, as the server sorts them; sorted again in case.
        proposals.sort((a, b) => (b.created_ms || 0) - (a.created_ms || 0));
        return proposals[0].id;
      }
    } catch (e) {
      message(`Waiting for a proposal… (${e.message})`);
    }
    await sleep(1000);
  }
}

async function start() {
  if (!proposalId) {
    proposalId = await newestProposal();
    // Record it in the URL (without a reload), so a refresh keeps this proposal.
    const f = new URLSearchParams({ id: proposalId });
    if (token) f.set('token', token);
    history.replaceState(null, '', `#${f}`);
    message(null);
  }
  showProposal();
  follow();
  try {
    applyState(await api(proposalPath()));
  } catch (e) {
    if (e instanceof ApiError && e.status === 404) gone();
    else notice(`Could not load the proposal: ${e.message}`);
  }
  if (!isGone) recheck();
}

start();
