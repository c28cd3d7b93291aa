// The operator station (docs/serve.md, docs/operator-page.md): follows one proposal of
// `spots-cli serve` live, draws its scene, the tested candidates and the returned poses with
// three.js, explains them (units, why candidates were rejected, the reasoner's warnings), and
// lets the operator re-rank the poses with an instruction and confirm one of them.
//
// Everything the page shows comes from the proposal's state, which arrives by server-sent
// events (`state`, and `progress` while the physics runs) and once by GET at the start, and
// from the tested candidates, fetched page by page (GET .../tested) once a result is done.
// Every tab watching a proposal applies the same states in revision order, so they agree;
// only the selection (which pose the operator is about to confirm) is local to a tab.

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

// ---------------------------------------------------------------------------------------------
// The URL fragment: `#id=...&token=abc` (the fragment never reaches the server).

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
  warnings: $('warnings'),
  units: $('units'),
  poses: $('poses'),
  details: $('details'),
  confirm: $('confirm'),
  chosen: $('chosen'),
  why: $('why'),
  form: $('instruction-form'),
  instruction: $('instruction'),
  apply: $('apply-instruction'),
  notice: $('notice'),
  view: $('view'),
  labels: $('labels'),
  leaders: $('leaders'),
  tooltip: $('tooltip'),
  resetView: $('reset-view'),
  topView: $('top-view'),
  help: $('help'),
  helpButton: $('help-button'),
  helpClose: $('help-close'),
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

/** `el('tag', {className, textContent, ...}, ...children)`: text only, never HTML. */
function el(tag, props = {}, ...children) {
  const e = document.createElement(tag);
  Object.assign(e, props);
  e.append(...children);
  return e;
}

/** A definition list of `[term, value, title?]` rows. */
function definitions(rows) {
  const dl = el('dl');
  for (const [k, v, title] of rows) {
    const dt = el('dt', { textContent: k });
    const dd = el('dd', { textContent: v });
    if (title) dt.title = dd.title = title;
    dl.append(dt, dd);
  }
  return dl;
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
  nudged: 0x69db7c,
  unstable: 0xc87070,
  pick: 0xffffff,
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

let ghosts = []; // [{group, material, meshes, label, points}], by index into result.candidates
let nudged = null; // the chosen nudged pose's ghost {group, material, label, points}, or null
const bodiesGroup = new THREE.Group(); // the scene's bodies (fixed grey, loose tan)
const candidatesGroup = new THREE.Group(); // the tested candidates, as points
const ghostsGroup = new THREE.Group(); // the returned poses, as translucent copies of the target
const nudgedGroup = new THREE.Group(); // a chosen nudged pose, as a green copy with edges
const pickGroup = new THREE.Group(); // the ring around the candidate under the pointer
scene.add(bodiesGroup, candidatesGroup, ghostsGroup, nudgedGroup, pickGroup);

// Renders on demand: only when something changed. The number labels (HTML over the canvas)
// are laid out after each render, where the ghosts are on screen.
let renderQueued = false;
function requestRender() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => {
    renderQueued = false;
    renderer.render(scene, camera);
    layoutLabels();
  });
}
controls.addEventListener('change', requestRender);

function resize() {
  const w = Math.max(1, ui.view.clientWidth);
  const h = Math.max(1, ui.view.clientHeight);
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  requestRender();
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
      if (o.material.map && o.material.map !== discTexture) o.material.map.dispose();
      o.material.dispose();
    }
  });
  group.clear();
}

/** A body's world-frame box, for framing the camera. */
function boxOf(object) {
  return new THREE.Box3().setFromObject(object);
}

// The default direction from the scene to the camera: from the front left (-y, +x), above.
const FRONT_LEFT = new THREE.Vector3(0.45, -1, 0.6).normalize();
const ABOVE = new THREE.Vector3(0, -0.02, 1).normalize(); // -y: the screen's up is +y

/** Points the camera at `box` from `direction` (from the box to the camera), fitting it all. */
function frame(box, direction = FRONT_LEFT, remember = true) {
  if (box.isEmpty()) return;
  const center = box.getCenter(new THREE.Vector3());
  const dir = direction.clone().normalize();
  // The box's extent across the view (right, up) and along it, from its eight corners.
  const right = new THREE.Vector3(0, 0, 1).cross(dir);
  if (right.lengthSq() < 1e-12) right.set(1, 0, 0);
  right.normalize();
  const up = dir.clone().cross(right).normalize();
  let halfWidth = 0.03;
  let halfHeight = 0.03;
  let halfDepth = 0;
  const d = new THREE.Vector3();
  for (let k = 0; k < 8; k++) {
    d.set(k & 1 ? box.max.x : box.min.x, k & 2 ? box.max.y : box.min.y, k & 4 ? box.max.z : box.min.z).sub(center);
    halfWidth = Math.max(halfWidth, Math.abs(d.dot(right)));
    halfHeight = Math.max(halfHeight, Math.abs(d.dot(up)));
    halfDepth = Math.max(halfDepth, Math.abs(d.dot(dir)));
  }
  const vfov = THREE.MathUtils.degToRad(camera.fov / 2);
  const hfov = Math.atan(Math.tan(vfov) * camera.aspect);
  // Far enough that the box's nearest face fits both fields of view, with a margin.
  const distance = halfDepth + Math.max(halfHeight / Math.tan(vfov), halfWidth / Math.tan(hfov)) * 1.1;
  camera.position.copy(center).addScaledVector(dir, distance);
  camera.near = distance / 100;
  camera.far = distance * 100;
  camera.updateProjectionMatrix();
  controls.target.copy(center);
  controls.update();
  if (remember) homeView = { box: box.clone(), direction: direction.clone() };
  requestRender();
}
let homeView = null; // {box, direction}: what "reset view" returns to

function resetView() {
  if (homeView) frame(homeView.box, homeView.direction, false);
}
function topView() {
  if (homeView) frame(homeView.box, ABOVE, false);
}
ui.resetView.addEventListener('click', resetView);
ui.topView.addEventListener('click', topView);

/**
 * The direction to look at the returned poses from, so that they hide each other as little as
 * they can: on a dish rack the plates stand in parallel slots, and seen face on they would
 * stand one behind the other; seen across the slots (along the plates' planes) each slot is
 * a sliver of its own. So every azimuth (in 5 degree steps, from 30 degrees above) is tried:
 * each ghost's outline is projected (orthographically) onto that view's plane, and the
 * azimuth whose outlines overlap least, pair by pair, wins; among equals, the one nearest the
 * usual front-left view. Null with fewer than two poses (the default view is as good).
 */
function separatingDirection(outlines) {
  const sets = outlines.filter((points) => points.length);
  if (sets.length < 2) return null;
  const elevation = THREE.MathUtils.degToRad(30);
  const ce = Math.cos(elevation);
  const se = Math.sin(elevation);
  const front = Math.atan2(FRONT_LEFT.y, FRONT_LEFT.x);
  let best = null;
  let bestCost = Infinity;
  for (let k = 0; k < 72; k++) {
    const az = (k * Math.PI) / 36;
    const c = Math.cos(az);
    const s = Math.sin(az);
    // Screen right (horizontal) and up of a camera at (ce·c, ce·s, se) looking at the origin.
    const rects = sets.map((points) => {
      let x0 = Infinity;
      let x1 = -Infinity;
      let y0 = Infinity;
      let y1 = -Infinity;
      for (const p of points) {
        const x = -s * p.x + c * p.y;
        const y = -se * c * p.x - se * s * p.y + ce * p.z;
        x0 = Math.min(x0, x);
        x1 = Math.max(x1, x);
        y0 = Math.min(y0, y);
        y1 = Math.max(y1, y);
      }
      return { x0, y0, x1, y1 };
    });
    let area = 0;
    for (const r of rects) area += Math.max((r.x1 - r.x0) * (r.y1 - r.y0), 1e-12);
    let shared = 0;
    for (let i = 0; i < rects.length; i++) for (let j = i + 1; j < rects.length; j++) shared += overlap(rects[i], rects[j]);
    // The share of the outlines' area that lies over another one, and a slight pull to the front.
    const cost = shared / area + 0.02 * (1 - Math.cos(az - front));
    if (cost < bestCost - 1e-9) {
      bestCost = cost;
      best = az;
    }
  }
  return new THREE.Vector3(ce * Math.cos(best), ce * Math.sin(best), se);
}

// The scene's geometry (GET .../geometry): drawn once, when the scene is prepared.
let geometry = null;
let targetParts = []; // the target's parts as geometries, shared by every ghost
let targetVertices = []; // up to 256 of the target's vertices (own frame), for its outline on screen
let geometryRequested = false;

async function loadGeometry(retry = true) {
  if (geometryRequested) return;
  geometryRequested = true;
  for (;;) {
    try {
      geometry = await api(proposalPath('/geometry'));
      break;
    } catch (e) {
      // 409 until the scene is prepared; anything else (a dropped connection) is retried too.
      if (!(e instanceof ApiError && e.status === 409)) console.warn('geometry:', e);
      if (!retry || isGone) return;
      await sleep(1000);
    }
  }
  if (isGone) return;
  drawBodies();
  showProposal();
  // Now the ghosts can be drawn, if the result came first.
  if (state && state.status === 'done' && state.result) {
    drawResult3d(state.result);
    restyle();
  }
  drawNudged();
  document.body.dataset.geometry = 'loaded';
}

/** The header's line: which proposal, and which object it places. */
function showProposal() {
  const target = geometry && geometry.target;
  ui.proposal.textContent = target
    ? `proposal ${proposalId} · placing ${target.label || target.name}`
    : `proposal ${proposalId}`;
  ui.proposal.title = ui.proposal.textContent;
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
  const parts = (geometry.target && geometry.target.parts) || [];
  targetParts = parts.map(partGeometry);
  const vertices = parts.flatMap((p) => p.vertices);
  const step = Math.max(1, Math.ceil(vertices.length / 256));
  targetVertices = vertices.filter((_, i) => i % step === 0).map((v) => new THREE.Vector3(v[0], v[1], v[2]));
  if (!framedResult) frame(framed.isEmpty() ? all : framed);
  requestRender();
}

// ---------------------------------------------------------------------------------------------
// What the numbers mean (docs/scene-format.md, "Outputs" and "Stability criteria").

/** Why a rollout ended, in words: `[label, meaning]` by `end` reason. */
function endReasons(result) {
  const c = criterionOf(result);
  const p = (result && result.params) || {};
  const tilt = c.type === 'pose_drift' ? `${fmt(c.max_tilt_deg, 0)}°` : 'the limit';
  const drift = c.type === 'pose_drift' ? `${fmt(c.max_drift, 3)} m` : 'the limit';
  const maxDrop = p.placement && typeof p.placement.max_drop === 'number' ? ` within ${fmt(p.placement.max_drop, 2)} m` : '';
  return {
    at_rest: ['at rest', 'stable: came to rest again after every kick'],
    horizon: ['horizon', 'stable: stayed within the limits to the end of the rollout'],
    tilted: ['tilted', `unstable: tilted more than ${tilt}`],
    drifted: ['drifted', `unstable: moved more than ${drift}`],
    fell_off: ['fell off', `unstable: dropped more than ${drift} (fell off its support)`],
    still_moving: ['still moving', 'unstable: still moving at the end of the rollout'],
    quaternion_deviation: [
      'q_w deviation',
      `unstable: q_w left its band (sigma ${c.type === 'spots_paper' ? fmt(c.sigma, 3) : '–'})`,
    ],
    blocked: ['blocked', 'not simulated: its start pose overlaps the scene'],
    no_support: ['no support', `not simulated: nothing below it${maxDrop}`],
    diverged: ['diverged', 'unstable: the simulation produced non-finite values'],
    skipped: ['skipped', 'not simulated: coarse to fine did not need it (exhaustive simulates it)'],
  };
}

function criterionOf(result) {
  const c = result && result.params && result.params.criterion;
  return c && typeof c === 'object' ? c : { type: 'pose_drift', max_tilt_deg: 20, max_drift: 0.03 };
}

/** What a pose's margin is, under the scene's criterion. */
function marginMeaning(result) {
  const c = criterionOf(result);
  if (c.type === 'spots_paper') {
    return `margin = r_s = 100·(q_w max − q_w min) over its rollout (the paper's reward: it grows with wobble; stable while q_w stays within ${fmt(c.sigma, 3)} of its first sample)`;
  }
  return `margin = r_s = min(1 − tilt/${fmt(c.max_tilt_deg, 0)}°, 1 − drift/${fmt(c.max_drift, 3)} m) over its rollout: 0 at a limit, 1 did not move`;
}

const DENSITY_MEANING =
  'density (1/m³): the weighted kernel density of the stable candidates around the pose, which the poses are drawn from; higher: more stable candidates near it, in the receptacle the reasoner chose';

/** The list's legend: what it is ranked by, and the units of its numbers. */
function showUnits(result) {
  if (!result) {
    ui.units.replaceChildren();
    return;
  }
  ui.units.replaceChildren(
    el('strong', { textContent: 'Ranked by density' }),
    ' (1/m³), highest first; margin 0 to 1 (1: did not move, 0: at a limit).',
  );
}

/** What the list's numbers mean, in full: the details pane when no pose is hovered. */
function meanings(result) {
  const beta = result.params && typeof result.params.beta === 'number' ? fmt(result.params.beta, 2) : 'β';
  return el(
    'div',
    { className: 'meanings' },
    el('span', { className: 'hint', textContent: 'Hover a pose for its details. What its numbers mean:' }),
    definitions([
      ['margin', marginMeaning(result).replace(/^margin = /, '')],
      ['density', DENSITY_MEANING.replace(/^density \(1\/m³\): /, 'in 1/m³: ')],
      ['reasonableness', "r_r: 1 within the receptacle radius of the receptacle the reasoner chose, else 0"],
      ['weight', `a candidate's weight in the density: ${beta}·r_s + (1 − ${beta})·r_r`],
    ]),
  );
}

/** The reasoner's warnings (an LLM that fell back to the embedded reasoner, say). */
function showWarnings(result) {
  const warnings = (result && result.reasoning && result.reasoning.warnings) || [];
  ui.warnings.hidden = warnings.length === 0;
  ui.warnings.replaceChildren(
    el('strong', { textContent: `Reasoner warning${warnings.length === 1 ? '' : 's'}` }),
    el('ul', {}, ...warnings.map((w) => el('li', { textContent: String(w) }))),
  );
}

/** The panel "Why candidates were rejected": the counts of `stats` and its end reasons. */
function showWhy(result) {
  if (!result || !result.stats) {
    ui.why.replaceChildren();
    ui.why.hidden = true;
    return;
  }
  ui.why.hidden = false;
  const s = result.stats;
  const reasons = endReasons(result);
  const r = result.reasoning;
  const confirmations = result.params && result.params.confirmations;
  const lines = [];
  if (r) {
    lines.push(
      el('div', {
        className: 'reasoner',
        textContent: `Reasoner ${r.reasoner} chose “${r.chosen}”${r.instruction ? ` for “${r.instruction}”` : ' (no instruction)'}.`,
      }),
    );
  } else {
    lines.push(el('div', { className: 'reasoner', textContent: 'No reasoner ran (r_r = 0 for every candidate).' }));
  }
  lines.push(
    el('div', {
      className: 'counts',
      textContent:
        `${s.tested ?? '–'} candidates tested · ${s.simulated ?? '–'} simulated · ${s.stable ?? '–'} stable · ` +
        `${s.dropped ?? 0} dropped at confirmation`,
    }),
  );
  const table = el('table', { className: 'ends' });
  const row = (end, n, label, meaning, kind) => {
    const tr = el(
      'tr',
      { className: kind },
      el('td', { className: 'n', textContent: String(n) }),
      el('td', { className: 'reason', textContent: label }),
      el('td', { className: 'meaning', textContent: meaning }),
    );
    tr.dataset.end = end;
    return tr;
  };
  // The rejected first (most first), then those dropped at confirmation, the stable, and
  // last those coarse to fine did not simulate.
  const kindOf = (end) => (end === 'at_rest' || end === 'horizon' ? 'stable' : end === 'skipped' ? 'skipped' : 'rejected');
  const order = { rejected: 0, stable: 1, skipped: 2 };
  const ends = Object.entries(s.ends || {}).filter(([, n]) => n > 0);
  ends.sort((a, b) => order[kindOf(a[0])] - order[kindOf(b[0])] || b[1] - a[1]);
  const dropped = s.dropped
    ? row(
        'dropped',
        s.dropped,
        'dropped',
        `stable, drawn, but failed one of its ${confirmations ?? ''} confirmation rollouts (harder kicks)`,
        'rejected',
      )
    : null;
  for (const [end, n] of ends) {
    if (dropped && !dropped.parentNode && kindOf(end) !== 'rejected') table.append(dropped);
    const [label, meaning] = reasons[end] || [end, ''];
    table.append(row(end, n, label, meaning, kindOf(end)));
  }
  if (dropped && !dropped.parentNode) table.append(dropped);
  lines.push(table);
  const loading = el('div', { className: 'hint tested-status' });
  loading.id = 'tested-status';
  lines.push(loading);
  ui.why.replaceChildren(...lines);
  showTestedStatus();
}

function showTestedStatus() {
  const e = document.getElementById('tested-status');
  if (!e) return;
  if (testedLoad && !tested) {
    e.textContent = `loading the tested candidates… ${testedLoad.loaded}${testedLoad.total != null ? ` of ${testedLoad.total}` : ''}`;
  } else if (tested) {
    e.textContent = 'In the view: stable candidates coloured by density, unstable ones red; hover one for why.';
  } else {
    e.textContent = '';
  }
}

// ---------------------------------------------------------------------------------------------
// The tested candidates: GET .../tested?offset=K&limit=N, page by page, once a result is done.

let tested = null; // the tested candidates of the result shown, by index; null until loaded
let testedLoad = null; // the fetch under way: {key, loaded, total}

const TESTED_PAGE = 5000;

/**
 * Loads every tested candidate of the result shown (key `key`, first applied at revision
 * `since`), and draws them. Pages must all come from one revision, no older than `since`: a
 * re-ranking between two pages (another revision) starts over, and a re-ranking after them
 * changes the result's key, which loads them again. A server that still sends `result.tested`
 * in the state needs no pages.
 */
async function loadTested(result, key, since) {
  if (Array.isArray(result.tested)) {
    tested = result.tested;
    testedLoad = null;
    testedLoaded();
    return;
  }
  const load = { key, loaded: 0, total: null };
  testedLoad = load;
  tested = null;
  showTestedStatus();
  const current = () => testedLoad === load && shownResultKey === key && !isGone;
  for (let attempt = 0; attempt < 5 && current(); attempt++) {
    const items = [];
    let revision = null;
    let total = null;
    let ok = true;
    try {
      while (total == null || items.length < total) {
        const page = await api(proposalPath(`/tested?offset=${items.length}&limit=${TESTED_PAGE}`));
        if (!current()) return;
        if (revision == null) revision = page.revision;
        if (page.revision !== revision || page.revision < since || page.offset !== items.length) {
          ok = false; // re-ranked meanwhile (or an old page): start over
          break;
        }
        total = page.total;
        if (!Array.isArray(page.items) || (page.items.length === 0 && items.length < total)) {
          ok = false;
          break;
        }
        items.push(...page.items);
        load.loaded = items.length;
        load.total = total;
        showTestedStatus();
      }
    } catch (e) {
      if (!current()) return;
      if (e instanceof ApiError && (e.status === 404 || e.status === 409)) {
        // Gone, or no longer done: the state that says so is on its way.
        console.warn('tested:', e.message);
        return;
      }
      console.warn('tested:', e);
      ok = false;
      await sleep(500 * (attempt + 1));
    }
    if (ok && current()) {
      tested = items;
      testedLoad = null;
      testedLoaded();
      return;
    }
  }
}

/** The tested candidates arrived: draw them, and the receptacles they give the list. */
function testedLoaded() {
  if (!state || !state.result) return;
  drawCandidates();
  drawList(state.result);
  showTestedStatus();
  restyle();
  document.body.dataset.tested = String(tested.length);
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

let pointCounts = { stable: 0, unstable: 0 };

function drawCandidates() {
  clearGroup(candidatesGroup);
  clearPick();
  const all = (tested || []).filter((t) => t.start && t.end !== 'skipped');
  const stable = all.filter((t) => t.stable);
  const unstable = all.filter((t) => !t.stable);
  pointCounts = { stable: stable.length, unstable: unstable.length };
  let maxDensity = 0;
  for (const t of stable) maxDensity = Math.max(maxDensity, t.density || 0);

  if (stable.length) {
    const positions = stable.flatMap(candidatePoint);
    const colors = stable.flatMap((t) => heat(maxDensity > 0 ? (t.density || 0) / maxDensity : 1).toArray());
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
    const m = new THREE.PointsMaterial({ size: 0.016, vertexColors: true, map: discTexture, alphaTest: 0.5 });
    const points = new THREE.Points(g, m);
    points.userData.items = stable;
    candidatesGroup.add(points);
  }
  if (unstable.length) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(unstable.flatMap(candidatePoint), 3));
    const m = new THREE.PointsMaterial({
      size: 0.01,
      color: COLORS.unstable,
      map: discTexture,
      transparent: true,
      opacity: 0.5,
      depthWrite: false,
    });
    const points = new THREE.Points(g, m);
    points.userData.items = unstable;
    candidatesGroup.add(points);
  }
  document.body.dataset.points = String(stable.length + unstable.length);
  requestRender();
}

/** A ghost of the target at `pose` ({position, quaternion [w, x, y, z]}), in `group`. */
function ghostAt(pose, material, userData, parent) {
  const group = new THREE.Group();
  const [qw, qx, qy, qz] = pose.quaternion; // the API's order is [w, x, y, z]
  group.position.set(pose.position[0], pose.position[1], pose.position[2]);
  group.quaternion.set(qx, qy, qz, qw); // three.js takes (x, y, z, w)
  const meshes = targetParts.map((g) => {
    const mesh = new THREE.Mesh(g, material);
    Object.assign(mesh.userData, userData);
    mesh.renderOrder = 5;
    group.add(mesh);
    return mesh;
  });
  parent.add(group);
  group.updateMatrixWorld(true);
  // Its outline's points in the world, for placing its label beside it on screen.
  const points = targetVertices.map((v) => v.clone().applyMatrix4(group.matrixWorld));
  return { group, meshes, points };
}

/** An HTML number label over the view (laid out beside its ghost by layoutLabels). */
function labelElement(text, index) {
  const e = el('div', { className: 'ghost-label', textContent: text });
  if (index != null) {
    e.dataset.index = String(index);
    e.addEventListener('pointerenter', () => setHovered(index));
    e.addEventListener('pointerleave', () => setHovered(null));
    e.addEventListener('click', () => select(index));
  }
  ui.labels.append(e);
  return e;
}

/** One ghost per returned pose: the target's parts at that pose, and its number. */
function drawGhosts(result) {
  clearGroup(ghostsGroup, true);
  for (const g of ghosts) g.label.remove();
  ghosts = [];
  if (targetParts.length) {
    result.candidates.forEach((c, i) => {
      const material = new THREE.MeshStandardMaterial({
        color: COLORS.ghost,
        transparent: true,
        opacity: 0.45,
        depthWrite: false,
        side: THREE.DoubleSide,
      });
      const g = ghostAt(c, material, { index: i }, ghostsGroup);
      ghosts.push({ ...g, material, label: labelElement(String(i + 1), i) });
    });
  }
  document.body.dataset.ghosts = String(ghosts.length);
}

/** The chosen pose when the operator (or a client) chose a nudged pose: a green ghost with edges. */
function drawNudged() {
  clearGroup(nudgedGroup, true);
  if (nudged) nudged.label.remove();
  nudged = null;
  const choice = state && state.choice;
  if (!isGone && choice && choice.source === 'pose' && targetParts.length) {
    const material = new THREE.MeshStandardMaterial({
      color: COLORS.nudged,
      transparent: true,
      opacity: 0.7,
      depthWrite: false,
      side: THREE.DoubleSide,
    });
    const g = ghostAt(choice, material, { nudged: true }, nudgedGroup);
    const edges = new THREE.LineBasicMaterial({ color: 0x0b3d16, depthTest: false, transparent: true, opacity: 0.9 });
    for (const part of targetParts) {
      const lines = new THREE.LineSegments(new THREE.EdgesGeometry(part, 20), edges);
      lines.renderOrder = 6;
      g.group.add(lines);
    }
    const label = labelElement('✓', null);
    label.classList.add('nudged');
    label.title = 'the chosen nudged pose';
    nudged = { ...g, material, label };
  }
  document.body.dataset.nudged = nudged ? '1' : '0';
  requestRender();
}

// ---------------------------------------------------------------------------------------------
// The number labels: HTML beside each ghost on screen, never on it, and apart from each other.

const LABEL_PX = 22; // a label's size
const LABEL_GAP = 4; // from its ghost

/** The screen rectangle (CSS pixels in the view) that `points` (world) cover, or null. */
function screenRect(points, w, h) {
  let x0 = Infinity;
  let y0 = Infinity;
  let x1 = -Infinity;
  let y1 = -Infinity;
  const v = new THREE.Vector3();
  for (const p of points) {
    v.copy(p).project(camera);
    if (v.z < -1 || v.z > 1) continue; // behind the camera or past the far plane
    const x = ((v.x + 1) / 2) * w;
    const y = ((1 - v.y) / 2) * h;
    x0 = Math.min(x0, x);
    y0 = Math.min(y0, y);
    x1 = Math.max(x1, x);
    y1 = Math.max(y1, y);
  }
  return x0 <= x1 ? { x0, y0, x1, y1 } : null;
}

function overlap(a, b) {
  const w = Math.min(a.x1, b.x1) - Math.max(a.x0, b.x0);
  const h = Math.min(a.y1, b.y1) - Math.max(a.y0, b.y0);
  return w > 0 && h > 0 ? w * h : 0;
}

let labelLayout = []; // [{index, label: rect, ghost: rect}] as last laid out (for tests)

/**
 * Places each ghost's label beside the ghost's outline on screen (above it, else to a side or
 * below, else stacked further up with a leader line), best pose first, so that no label covers
 * its own ghost or another label, and covers other ghosts as little as it can.
 */
function layoutLabels() {
  const w = ui.view.clientWidth;
  const h = ui.view.clientHeight;
  const items = ghosts.map((g, i) => ({ g, index: i }));
  if (nudged) items.unshift({ g: nudged, index: 'nudged' });
  const rects = items.map(({ g }) => screenRect(g.points, w, h));
  const placed = [];
  const lines = [];
  labelLayout = [];
  const L = LABEL_PX;
  items.forEach(({ g, index }, k) => {
    const r = rects[k];
    if (!r) {
      g.label.hidden = true;
      return;
    }
    g.label.hidden = false;
    const cx = (r.x0 + r.x1) / 2;
    const cy = (r.y0 + r.y1) / 2;
    const options = [];
    const add = (x, y, far) => options.push({ x0: x, y0: y, x1: x + L, y1: y + L, far });
    add(cx - L / 2, r.y0 - LABEL_GAP - L, 0); // above
    add(r.x1 + LABEL_GAP, cy - L / 2, 0.2); // right
    add(r.x0 - LABEL_GAP - L, cy - L / 2, 0.2); // left
    add(r.x1 + LABEL_GAP, r.y0 - LABEL_GAP - L, 0.3); // above right
    add(r.x0 - LABEL_GAP - L, r.y0 - LABEL_GAP - L, 0.3); // above left
    add(cx - L / 2, r.y1 + LABEL_GAP, 0.4); // below
    for (let up = 1; up <= 6; up++) {
      for (const side of [0, -1, 1]) add(cx - L / 2 + side * (L + 2), r.y0 - LABEL_GAP - L - up * (L + 2), up + Math.abs(side) * 0.5);
    }
    let best = null;
    let bestCost = Infinity;
    for (const o of options) {
      let cost = o.far;
      if (o.x0 < 0 || o.y0 < 0 || o.x1 > w || o.y1 > h) cost += 1000;
      if (overlap(o, r) > 0) cost += 10000;
      for (const p of placed) if (overlap(o, p) > 0) cost += 5000 + overlap(o, p);
      rects.forEach((other, j) => {
        if (other && j !== k) cost += (4 * overlap(o, other)) / (L * L);
      });
      if (cost < bestCost) {
        bestCost = cost;
        best = o;
      }
    }
    placed.push(best);
    g.label.style.left = `${best.x0}px`;
    g.label.style.top = `${best.y0}px`;
    labelLayout.push({ index, label: best, ghost: r });
    // A leader line from a label that is not right beside its ghost.
    const nx = Math.min(Math.max((best.x0 + best.x1) / 2, r.x0), r.x1);
    const ny = Math.min(Math.max((best.y0 + best.y1) / 2, r.y0), r.y1);
    const lx = (best.x0 + best.x1) / 2;
    const ly = (best.y0 + best.y1) / 2;
    if (Math.hypot(lx - nx, ly - ny) > L / 2 + LABEL_GAP + 3) lines.push([lx, ly, nx, ny, index]);
  });
  ui.leaders.setAttribute('viewBox', `0 0 ${w} ${h}`);
  ui.leaders.replaceChildren(
    ...lines.map(([x1, y1, x2, y2, index]) => {
      const line = document.createElementNS('http://www.w3.org/2000/svg', 'line');
      line.setAttribute('x1', x1);
      line.setAttribute('y1', y1);
      line.setAttribute('x2', x2);
      line.setAttribute('y2', y2);
      line.dataset.index = String(index);
      return line;
    }),
  );
}

// ---------------------------------------------------------------------------------------------
// The returned poses' details.

const fmt = (x, digits = 3) => (typeof x === 'number' && Number.isFinite(x) ? x.toFixed(digits) : '–');

/** The receptacle of a returned pose: the reasoner's choice when it scored 1, else its support. */
function receptacleOf(result, c) {
  if (c.reasonableness === 1 && result.reasoning && result.reasoning.chosen) return result.reasoning.chosen;
  const t = testedOf(c);
  return t ? t.support : null;
}

/** The tested candidate a returned pose came from (`tested[c.index]`), once loaded. */
function testedOf(c) {
  if (!tested) return null;
  const t = tested[c.index];
  return t && t.index === c.index ? t : tested.find((x) => x.index === c.index) || null;
}

/** The reasoner's rationale for the receptacle of a pose. */
function rationaleOf(result, receptacle) {
  const r = result.reasoning;
  if (!r) return null;
  const ranked = (r.ranking || []).find((x) => x.name === receptacle);
  if (ranked && ranked.rationale) return ranked.rationale;
  return r.rationale || null;
}

/** How far a rollout moved, against the criterion's limits. */
function motionOf(result, t) {
  const c = criterionOf(result);
  const tilt = `${fmt(t.max_tilt_deg, 1)}°`;
  const drift = `${fmt(t.max_drift, 4)} m`;
  if (c.type === 'pose_drift') {
    return [
      ['max tilt', `${tilt} (limit ${fmt(c.max_tilt_deg, 0)}°)`, 'the largest tilt from the placed orientation over the rollout'],
      ['max drift', `${drift} (limit ${fmt(c.max_drift, 3)} m)`, 'the largest move from the placed position over the rollout'],
    ];
  }
  return [
    ['max tilt', tilt],
    ['max drift', drift],
    ['q_w range', (t.qw_range || []).map((x) => fmt(x, 4)).join(' to ')],
  ];
}

/** The details of pose `i` as a definition list (text only: the rationale may come from an LLM). */
function detailsOf(i) {
  const result = state.result;
  const c = result.candidates[i];
  const receptacle = receptacleOf(result, c);
  const t = testedOf(c);
  const beta = result.params && typeof result.params.beta === 'number' ? result.params.beta : null;
  const rows = [
    ['receptacle', receptacle || '–'],
    ['margin', `${fmt(c.stability)} (r_s, 0 to 1)`, marginMeaning(result)],
    ['density', `${fmt(c.density, 1)} /m³ (the list's order)`, DENSITY_MEANING],
    [
      'reasonableness',
      `${fmt(c.reasonableness, 2)} (r_r: ${c.reasonableness === 1 ? "in the reasoner's receptacle" : 'elsewhere'})`,
      "r_r: 1 within the receptacle radius of the receptacle the reasoner chose, else 0",
    ],
    [
      'weight',
      `${fmt(c.weight, 3)}${beta != null ? ` (β·r_s + (1 − β)·r_r, β = ${fmt(beta, 2)})` : ''}`,
      "the candidate's weight in the density",
    ],
    ...(t ? motionOf(result, t) : []),
    ['orientation', `${c.orientation ?? '–'}, yaw ${fmt(c.yaw_deg, 0)}°`],
    ['position', c.position.map((x) => fmt(x)).join(', ') + ' m (world, z up)'],
    ['quaternion', c.quaternion.map((x) => fmt(x)).join(', ') + ' (w, x, y, z)'],
    ['rationale', rationaleOf(result, receptacle) || '–'],
  ];
  return el('div', {}, el('strong', { textContent: `#${i + 1}` }), definitions(rows));
}

/** A short summary of pose `i`, for the tooltip over the 3D view. */
function summaryOf(i) {
  const result = state.result;
  const c = result.candidates[i];
  const root = el(
    'div',
    {},
    el('strong', { textContent: `#${i + 1} ${receptacleOf(result, c) || ''}` }),
    el('div', { textContent: `margin ${fmt(c.stability)} · density ${fmt(c.density, 1)} /m³` }),
  );
  if (!locked()) root.append(el('div', { className: 'hint', textContent: 'click to select' }));
  return root;
}

/** The tooltip of a tested candidate (a point in the view): its verdict and why. */
function candidateSummary(t) {
  const result = state.result;
  const [label, meaning] = endReasons(result)[t.end] || [t.end, ''];
  const rows = [
    ['end', `${label}: ${meaning}`],
    ...motionOf(result, t),
    ['support', t.support || '–'],
    ['orientation', `#${t.orientation}, yaw ${fmt(t.yaw_deg, 0)}°`],
    ['steps', String(t.steps ?? '–')],
  ];
  if (t.stable) {
    rows.splice(1, 0, ['margin', fmt(t.stability)], ['density', `${fmt(t.density, 1)} /m³`]);
  }
  return el(
    'div',
    {},
    el('strong', { textContent: `candidate ${t.index}: ${t.stable ? 'stable' : 'rejected'}` }),
    definitions(rows),
  );
}

/** The tooltip of the chosen nudged pose. */
function nudgedSummary() {
  const c = state.choice;
  return el(
    'div',
    {},
    el('strong', { textContent: 'chosen: a nudged pose' }),
    definitions([
      ['position', c.position.map((x) => fmt(x)).join(', ') + ' m'],
      ['quaternion', c.quaternion.map((x) => fmt(x)).join(', ') + ' (w, x, y, z)'],
      ['margin', fmt(c.stability)],
      ['receptacle', c.receptacle || '–'],
    ]),
  );
}

function drawList(result) {
  ui.poses.replaceChildren();
  result.candidates.forEach((c, i) => {
    const receptacle = receptacleOf(result, c);
    const li = el(
      'li',
      {},
      el('span', { className: 'num', textContent: String(i + 1) }),
      el(
        'div',
        { className: 'body' },
        el(
          'div',
          {},
          el('span', { className: 'receptacle', textContent: receptacle || (tested ? '(no receptacle)' : '…') }),
          el('span', {
            className: 'figures',
            textContent: ` · margin ${fmt(c.stability)} · density ${fmt(c.density, 1)} /m³`,
          }),
        ),
        el('div', { className: 'why', textContent: rationaleOf(result, receptacle) || '' }),
      ),
    );
    li.dataset.index = String(i);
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

const candidates = () => (!isGone && state && state.status === 'done' && state.result ? state.result.candidates : []);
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
  const row = ui.poses.querySelector(`li[data-index="${i}"]`);
  if (row) row.scrollIntoView({ block: 'nearest' });
}

/** Moves the selection by `delta` along the list (the first or last pose when none is). */
function moveSelection(delta) {
  const n = candidates().length;
  if (locked() || !n) return;
  if (selected == null) select(delta > 0 ? 0 : n - 1);
  else select(Math.min(Math.max(selected + delta, 0), n - 1));
}

/** The choice's index, when it is one of the returned poses. */
function chosenIndex() {
  const choice = state && state.choice;
  return choice && choice.source === 'candidate' && Number.isInteger(choice.index) ? choice.index : null;
}

/** Brings the list, the ghosts, the details and the buttons up to date with hover and selection. */
function restyle() {
  const chosen = chosenIndex();
  const someChoice = !!(state && state.choice);
  for (const li of ui.poses.children) {
    const i = Number(li.dataset.index);
    li.classList.toggle('hovered', i === hovered);
    li.classList.toggle('selected', i === selected && !someChoice);
    li.classList.toggle('chosen', i === chosen);
  }
  ui.poses.classList.toggle('locked', locked());
  ghosts.forEach((g, i) => {
    const color =
      i === chosen
        ? COLORS.chosen
        : i === selected && !someChoice
          ? COLORS.selected
          : i === hovered
            ? COLORS.hovered
            : COLORS.ghost;
    g.material.color.set(color);
    g.material.opacity = i === hovered || i === selected || i === chosen ? 0.75 : someChoice ? 0.25 : 0.4;
    g.label.classList.toggle('hovered', i === hovered);
    g.label.classList.toggle('selected', i === selected && !someChoice);
    g.label.classList.toggle('chosen', i === chosen);
    // Once chosen, the other poses' numbers fade.
    g.label.classList.toggle('faded', someChoice && i !== chosen);
  });
  const shown = hovered ?? selected ?? chosen;
  if (shown != null && shown < candidates().length) {
    ui.details.replaceChildren(detailsOf(shown));
  } else if (state && state.choice && state.choice.source === 'pose') {
    ui.details.replaceChildren(nudgedSummary());
  } else if (candidates().length) {
    ui.details.replaceChildren(meanings(state.result));
  } else {
    ui.details.replaceChildren();
  }
  ui.confirm.disabled = locked() || selected == null || confirming;
  ui.confirm.textContent = selected != null && !locked() ? `Confirm #${selected + 1}` : 'Confirm';
  document.body.dataset.selected = selected == null ? '' : String(selected);
  updateApply();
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

// ---------------------------------------------------------------------------------------------
// The keyboard (the help overlay, `?`, lists every key).

function setHelp(open) {
  ui.help.hidden = !open;
  document.body.dataset.help = open ? 'open' : 'closed';
  if (open) ui.helpClose.focus();
  else if (document.activeElement === ui.helpClose) ui.helpClose.blur();
}
ui.helpButton.addEventListener('click', () => setHelp(ui.help.hidden));
ui.helpClose.addEventListener('click', () => setHelp(false));
ui.help.addEventListener('click', (e) => {
  if (e.target === ui.help) setHelp(false); // a click beside the card
});

// Digits typed within DIGITS_MS of each other make one number: 1 then 2 selects #12 (when
// there are 12 poses or more; else #2).
const DIGITS_MS = 800;
let digits = '';
let digitsAt = 0;

function typeDigit(d) {
  const n = candidates().length;
  const now = performance.now();
  let typed = now - digitsAt <= DIGITS_MS ? digits + d : d;
  if (!(Number(typed) >= 1 && Number(typed) <= n)) typed = d;
  digits = typed;
  digitsAt = now;
  const k = Number(typed);
  if (k >= 1 && k <= n) select(k - 1);
}

/** Whether a key typed into `t` is its own: a text field's, or Enter or space on a button. */
function keyBelongsTo(t, e) {
  if (!(t instanceof Element)) return false;
  if (t.closest('input, textarea, select, [contenteditable=""], [contenteditable="true"]')) return true;
  return t.closest('button, a[href], summary') != null && (e.key === 'Enter' || e.key === ' ');
}

document.addEventListener('keydown', (e) => {
  if (e.ctrlKey || e.metaKey || e.altKey || e.isComposing) return;
  const t = e.target;
  if (t === ui.instruction && e.key === 'Escape') {
    // Escape in the instruction box: back to the current instruction, out of the box.
    instructionEdited = false;
    ui.instruction.value = (state && state.instruction) || '';
    ui.instruction.blur();
    updateApply();
    return;
  }
  if (keyBelongsTo(t, e)) return;
  if (e.key === '?') {
    e.preventDefault();
    setHelp(ui.help.hidden);
    return;
  }
  if (e.key === 'Escape') {
    if (!ui.help.hidden) setHelp(false);
    else if (selected != null) {
      selected = null;
      digits = '';
      restyle();
    }
    return;
  }
  if (!ui.help.hidden) return; // the help is open: only ? and Escape
  if (/^[0-9]$/.test(e.key)) {
    typeDigit(e.key);
  } else if (e.key === 'ArrowDown' || e.key === 'j') {
    e.preventDefault();
    moveSelection(1);
  } else if (e.key === 'ArrowUp' || e.key === 'k') {
    e.preventDefault();
    moveSelection(-1);
  } else if (e.key === 'Enter') {
    e.preventDefault();
    confirm();
  } else if (e.key === 'r') {
    resetView();
  } else if (e.key === 't') {
    topView();
  }
});

// ---------------------------------------------------------------------------------------------
// Hovering and clicking in the 3D view: the ghosts, the nudged pose and the candidate points.

const raycaster = new THREE.Raycaster();
const pointer = new THREE.Vector2();
let pressedAt = null;
const PICK_PX = 6; // how near (on screen) the pointer must be to a candidate point

function setPointer(event) {
  const rect = renderer.domElement.getBoundingClientRect();
  pointer.set(((event.clientX - rect.left) / rect.width) * 2 - 1, -((event.clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(pointer, camera);
}

/** What is under the pointer: {ghost: i}, {nudged: true}, {candidate: t} or null. */
function pickAt(event) {
  setPointer(event);
  const hits = raycaster.intersectObjects([...ghostsGroup.children, ...nudgedGroup.children], true);
  for (const h of hits) {
    if (h.object.userData.nudged) return { nudged: true };
    if (h.object.userData.index != null) return { ghost: h.object.userData.index };
  }
  // The candidates: the nearest point to the ray within PICK_PX on screen, at the distance of
  // the orbit's centre (points nearer or farther get a slightly different tolerance).
  const h = Math.max(1, ui.view.clientHeight);
  const distance = camera.position.distanceTo(controls.target);
  const perPixel = (2 * distance * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2))) / h;
  raycaster.params.Points.threshold = PICK_PX * perPixel;
  let best = null;
  for (const points of candidatesGroup.children) {
    for (const hit of raycaster.intersectObject(points, false)) {
      if (!best || hit.distanceToRay < best.distanceToRay) best = { distanceToRay: hit.distanceToRay, t: points.userData.items[hit.index] };
    }
  }
  return best ? { candidate: best.t } : null;
}

let pickRing = null;
function clearPick() {
  if (pickRing) {
    pickGroup.remove(pickRing);
    pickRing.geometry.dispose();
    pickRing.material.dispose();
    pickRing = null;
    requestRender();
  }
  document.body.dataset.picked = '';
}

/** A ring around the candidate under the pointer. */
function showPick(t) {
  clearPick();
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(candidatePoint(t), 3));
  const m = new THREE.PointsMaterial({ size: 0.03, color: COLORS.pick, map: ringTexture, transparent: true, depthTest: false });
  pickRing = new THREE.Points(g, m);
  pickRing.renderOrder = 20;
  pickGroup.add(pickRing);
  document.body.dataset.picked = String(t.index);
  requestRender();
}

const ringTexture = (() => {
  const c = document.createElement('canvas');
  c.width = c.height = 64;
  const g = c.getContext('2d');
  g.beginPath();
  g.arc(32, 32, 26, 0, 2 * Math.PI);
  g.lineWidth = 8;
  g.strokeStyle = '#fff';
  g.stroke();
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
})();

function showTooltip(event, content) {
  const rect = ui.view.getBoundingClientRect();
  ui.tooltip.replaceChildren(content);
  ui.tooltip.hidden = false;
  const w = ui.tooltip.offsetWidth;
  const h = ui.tooltip.offsetHeight;
  let x = event.clientX - rect.left + 14;
  let y = event.clientY - rect.top + 14;
  if (x + w > rect.width - 4) x = Math.max(4, event.clientX - rect.left - 14 - w);
  if (y + h > rect.height - 4) y = Math.max(4, event.clientY - rect.top - 14 - h);
  ui.tooltip.style.left = `${x}px`;
  ui.tooltip.style.top = `${y}px`;
}

function hideTooltip() {
  ui.tooltip.hidden = true;
  document.body.dataset.tooltip = '';
}

renderer.domElement.addEventListener('pointermove', (e) => {
  if (pressedAt) return; // orbiting
  const picked = state && state.result ? pickAt(e) : null;
  const i = picked && picked.ghost != null ? picked.ghost : null;
  setHovered(i);
  renderer.domElement.style.cursor = i != null && !locked() ? 'pointer' : '';
  if (picked && picked.candidate) showPick(picked.candidate);
  else clearPick();
  if (i != null) {
    showTooltip(e, summaryOf(i));
    document.body.dataset.tooltip = `pose ${i}`;
    const row = ui.poses.querySelector(`li[data-index="${i}"]`);
    if (row) row.scrollIntoView({ block: 'nearest' });
  } else if (picked && picked.nudged) {
    showTooltip(e, nudgedSummary());
    document.body.dataset.tooltip = 'nudged';
  } else if (picked && picked.candidate) {
    showTooltip(e, candidateSummary(picked.candidate));
    document.body.dataset.tooltip = `candidate ${picked.candidate.index}`;
  } else {
    hideTooltip();
  }
});
renderer.domElement.addEventListener('pointerleave', () => {
  hideTooltip();
  clearPick();
  setHovered(null);
});
renderer.domElement.addEventListener('pointerdown', (e) => {
  pressedAt = { x: e.clientX, y: e.clientY };
  hideTooltip();
});
renderer.domElement.addEventListener('pointerup', (e) => {
  const p = pressedAt;
  pressedAt = null;
  // A click, not a drag: select the ghost under the pointer.
  if (p && Math.hypot(e.clientX - p.x, e.clientY - p.y) < 5 && e.button === 0) {
    const picked = pickAt(e);
    if (picked && picked.ghost != null) select(picked.ghost);
  }
});

// ---------------------------------------------------------------------------------------------
// The instruction.

let instructionEdited = false; // the operator typed: keep their text
let applying = false;

/** Apply re-ranks: only with a result to re-rank, not chosen, and a new instruction typed. */
function updateApply() {
  const text = ui.instruction.value.trim();
  const current = ((state && state.instruction) || '').trim();
  ui.apply.disabled = applying || locked() || !text || text === current;
  ui.apply.title = locked()
    ? state && state.choice
      ? 'already chosen'
      : 'nothing to re-rank yet'
    : text === current
      ? 'type a new instruction first'
      : 're-rank the poses with this instruction';
}

ui.instruction.addEventListener('input', () => {
  instructionEdited = true;
  updateApply();
});
ui.form.addEventListener('submit', async (e) => {
  e.preventDefault();
  updateApply();
  if (ui.apply.disabled) return;
  const instruction = ui.instruction.value.trim();
  applying = true;
  updateApply();
  try {
    const next = await api(proposalPath('/instruction'), { method: 'POST', body: { instruction } });
    notice(null);
    instructionEdited = false;
    if (next && typeof next.revision === 'number') applyState(next);
  } catch (err) {
    notice(`Instruction failed: ${err.message}`);
  } finally {
    applying = false;
    updateApply();
  }
});

// ---------------------------------------------------------------------------------------------
// Applying a state.

let state = null; // the newest state applied
let shownResultKey = null; // what the list and the ghosts show now
let framedResult = false; // the camera was pointed at the candidates once

/** Draws the result in 3D: the candidates, and the ghosts once the target's geometry is here. */
function drawResult3d(result) {
  drawCandidates();
  drawGhosts(result);
  if (!framedResult && geometry) {
    framedResult = true;
    const box = new THREE.Box3();
    for (const g of ghosts) box.union(boxOf(g.group));
    if (box.isEmpty()) {
      // No pose (no stable placement): the whole scene.
      box.union(boxOf(bodiesGroup));
    } else {
      // The poses and what is around them (not the whole table).
      box.expandByScalar(0.06);
    }
    frame(box, separatingDirection(ghosts.map((g) => g.points)) || FRONT_LEFT);
  }
  requestRender();
}

/** Clears the result from the list, the panel and the 3D view. */
function clearResult() {
  ui.poses.replaceChildren();
  clearGroup(candidatesGroup);
  clearGroup(ghostsGroup, true);
  for (const g of ghosts) g.label.remove();
  ghosts = [];
  tested = null;
  testedLoad = null;
  clearPick();
  hideTooltip();
  showUnits(null);
  showWarnings(null);
  showWhy(null);
  document.body.dataset.ghosts = '0';
  document.body.dataset.points = '0';
  document.body.dataset.tested = '0';
  requestRender();
}

/** Applies a proposal's state; an older revision than the one shown is ignored. */
function applyState(next, fromStream = false) {
  if (isGone || (state && next.revision < state.revision)) return;
  const previous = state;
  state = next;
  const status = next.status;

  const badge = next.choice ? 'chosen' : status;
  ui.statusWord.textContent = badge;
  document.body.dataset.badge = badge;
  showProgress(next.progress);

  if (status === 'failed') {
    const e = next.error || {};
    message(`Failed: ${e.message || 'unknown error'}${e.field ? ` (${e.field})` : ''}`, true);
  } else if (status === 'cancelled') {
    message('Cancelled', true);
  } else if (status === 'done' && next.result && next.result.candidates.length === 0) {
    message('No stable placement found: see why below.', false);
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
  const key = result
    ? JSON.stringify([result.candidates, result.reasoning && [result.reasoning.chosen, result.reasoning.instruction]])
    : null;
  if (key !== shownResultKey) {
    shownResultKey = key;
    selected = null;
    hovered = null;
    clearResult();
    if (result) {
      showUnits(result);
      showWarnings(result);
      showWhy(result);
      drawList(result);
      drawResult3d(result);
      loadTested(result, key, next.revision);
    }
  } else if (result) {
    showWarnings(result);
  }

  if (!instructionEdited && document.activeElement !== ui.instruction) ui.instruction.value = next.instruction || '';

  const choice = next.choice;
  if (choice) {
    ui.chosen.hidden = false;
    ui.chosen.textContent =
      choice.source === 'candidate'
        ? `Chosen: #${choice.index + 1}`
        : `Chosen: a nudged pose at ${choice.position.map((x) => fmt(x)).join(', ')} m`;
    selected = null;
  } else {
    ui.chosen.hidden = true;
  }
  if (JSON.stringify(choice) !== JSON.stringify(previous && previous.choice)) drawNudged();
  restyle();

  // Last, so that a watcher (or a test) waiting on them sees everything above done.
  if (fromStream) document.body.dataset.streamRevision = String(next.revision);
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
    applyState(JSON.parse(e.data), true);
  });
  events.addEventListener('progress', (e) => {
    if (!state || (state.status !== 'running' && state.status !== 'queued')) return;
    state.progress = JSON.parse(e.data);
    showProgress(state.progress);
  });
  // The server's last event when the proposal is deleted or forgotten.
  events.addEventListener('deleted', () => gone());
  events.addEventListener('open', () => {
    notice(null);
    document.body.dataset.stream = 'open';
  });
  events.addEventListener('error', async () => {
    // EventSource reconnects by itself; say so, and stop when the proposal is gone.
    if (isGone) return;
    document.body.dataset.stream = 'lost';
    notice('Connection to the server lost; reconnecting…');
    try {
      applyState(await api(proposalPath()));
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) gone();
    }
  });
}

// A page left for another (and kept in the back/forward cache) closes its stream: an open one
// would hold one of the browser's six connections to this server all along. Back on it, the
// stream opens again and the state is read anew.
window.addEventListener('pagehide', () => {
  if (events) events.close();
  events = null;
});
window.addEventListener('pageshow', async (e) => {
  if (!e.persisted || isGone || !proposalId || events) return;
  follow();
  try {
    applyState(await api(proposalPath()));
  } catch (err) {
    if (err instanceof ApiError && err.status === 404) gone();
  }
});

/** A slow safety net beside the stream: a state it missed (or a `deleted` event lost with a
 * dropped connection) shows within this many milliseconds. */
const RECHECK_MS = 10000;

async function recheck() {
  for (;;) {
    await sleep(RECHECK_MS);
    if (isGone) return;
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
/** The proposal was deleted or forgotten: nothing of it is left to choose. */
function gone() {
  if (isGone) return;
  isGone = true;
  if (events) events.close();
  ui.statusWord.textContent = 'missing';
  document.body.dataset.badge = 'missing';
  document.body.dataset.status = 'missing';
  message(`No proposal ${proposalId} (it was deleted, or forgotten by the server)`, true);
  shownResultKey = null;
  selected = null;
  hovered = null;
  clearResult();
  drawNudged();
  ui.chosen.hidden = true;
  ui.progress.hidden = true;
  ui.progressText.textContent = '';
  restyle();
}

/** Without an id: waits for the newest proposal and opens it. */
async function newestProposal() {
  ui.statusWord.textContent = 'waiting';
  document.body.dataset.badge = 'waiting';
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

// What tests (and a curious operator, in the console) can ask the view.
window.spotsPage = {
  /** The camera's direction from the orbit's centre to the camera, [x, y, z]. */
  viewDirection: () => camera.position.clone().sub(controls.target).normalize().toArray(),
  /** The labels and their ghosts' rectangles on screen, as last laid out. */
  labelLayout: () => labelLayout.map((l) => ({ ...l })),
  /** Up to `n` candidate points of one kind (`stable` or `unstable`) on screen: [{x, y, index}]
   * in client pixels, inside the view. */
  candidatesOnScreen(kind = 'unstable', n = 20) {
    const rect = renderer.domElement.getBoundingClientRect();
    const points = candidatesGroup.children.find((p) => (p.userData.items[0] || {}).stable === (kind === 'stable'));
    if (!points) return [];
    const out = [];
    const v = new THREE.Vector3();
    const items = points.userData.items;
    const step = Math.max(1, Math.floor(items.length / (n * 4)));
    for (let i = 0; i < items.length && out.length < n; i += step) {
      v.set(...candidatePoint(items[i])).project(camera);
      const x = ((v.x + 1) / 2) * rect.width;
      const y = ((1 - v.y) / 2) * rect.height;
      if (v.z < -1 || v.z > 1 || x < 10 || y < 40 || x > rect.width - 10 || y > rect.height - 40) continue;
      out.push({ x: rect.left + x, y: rect.top + y, index: items[i].index });
    }
    return out;
  },
};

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

setHelp(false);
start();
