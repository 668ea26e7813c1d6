// tracetwin ui front end: the cell live (three.js) and the guided run or training, all through
// the server's WebSocket (/ws). Units mm, the twin's world frame (z up).
import * as THREE from 'three';
import { OrbitControls } from '/lib/OrbitControls.js';

const $ = (id) => document.getElementById(id);
// What a test (and a curious user) can read: window.tt.
const tt = (window.tt = {
  frames: 0,
  tracked: 0,
  trace: 0,
  geoms: 0,
  steps: {},
  errors: [],
  done: null,
  score: null,
  attempts: [],
  hello: null,
  data: {},
  coach: []
});

// ---- 3D view ----
const view = $('view');
// Drawn when something changed, at most `?fps=N` times a second (default 10): a browser that
// renders in software (no GPU) keeps time for the page's own work with a low N.
let dirty = true, lastRender = 0;
const renderInterval = 1000 / (Number(new URLSearchParams(location.search).get('fps')) || 10);
let renderer = null;
try {
  renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
} catch (e) {
  console.warn('no WebGL: the 3D view is off', e.message);
}
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(40, 1, 5, 20000);
camera.up.set(0, 0, 1);
camera.position.set(1800, -1600, 1500);
let controls = null;
if (renderer) {
  view.appendChild(renderer.domElement);
  controls = new OrbitControls(camera, renderer.domElement);
  controls.addEventListener('change', () => { dirty = true; });
}
scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(1000, -800, 2500);
scene.add(sun);

function resize() {
  const w = view.clientWidth, h = view.clientHeight || 600;
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  if (renderer) renderer.setSize(w, h);
  dirty = true;
}
window.addEventListener('resize', resize);
resize();

const bodies = new Map();  // body id -> Group
function place(obj, p) {  // p = [x, y, z, qw, qx, qy, qz]
  obj.position.set(p[0], p[1], p[2]);
  obj.quaternion.set(p[4], p[5], p[6], p[3]);
}
function geomMesh(g) {
  const [sx, sy, sz] = g.size;
  let geo;
  const alongZ = (geom) => geom.rotateX(Math.PI / 2);  // three's round shapes lie along y
  switch (g.type) {
    case 'box': geo = new THREE.BoxGeometry(2 * sx, 2 * sy, 2 * sz); break;
    case 'sphere': geo = new THREE.SphereGeometry(sx, 20, 12); break;
    case 'ellipsoid': geo = new THREE.SphereGeometry(1, 20, 12).scale(sx, sy, sz); break;
    case 'cylinder': geo = alongZ(new THREE.CylinderGeometry(sx, sx, 2 * sy, 32)); break;
    case 'capsule': geo = alongZ(new THREE.CapsuleGeometry(sx, 2 * sy, 6, 16)); break;
    case 'plane': geo = new THREE.PlaneGeometry(sx > 0 ? 2 * sx : 3000, sy > 0 ? 2 * sy : 3000); break;
    case 'mesh': {
      geo = new THREE.BufferGeometry();
      geo.setAttribute('position', new THREE.Float32BufferAttribute(g.vertices, 3));
      geo.setIndex(g.faces);
      geo.computeVertexNormals();
      break;
    }
    default: return null;
  }
  const [r, gg, b, a] = g.rgba;
  const mat = new THREE.MeshStandardMaterial({ color: new THREE.Color(r, gg, b), roughness: 0.8,
    transparent: a < 1, opacity: a, side: g.type === 'plane' ? THREE.DoubleSide : THREE.FrontSide });
  const m = new THREE.Mesh(geo, mat);
  place(m, g.pose);
  return m;
}
const tracked = new Map();
function trackedAxes(name) {
  if (!tracked.has(name)) {
    const a = new THREE.AxesHelper(80);
    scene.add(a);
    tracked.set(name, a);
  }
  return tracked.get(name);
}
function body(id) {
  if (!bodies.has(id)) {
    const grp = new THREE.Group();
    scene.add(grp);
    bodies.set(id, grp);
  }
  return bodies.get(id);
}

// Layers of points and lines, one per kind of data, in fixed colours (the same as the legend).
const layers = {
  task: { color: 0x000000, line: true, label: 'task (truth)' },
  filtered: { color: 0x1f77b4, line: true, label: 'filtered' },
  path_only: { color: 0xff7f0e, line: true, label: 'path only' },
  registered: { color: 0x9467bd, line: true, label: 'registered' },
  reconstructed: { color: 0x2ca02c, line: true, label: 'reconstructed' },
  cloud: { color: 0x888888, line: false, size: 2, label: 'scan cloud' },
  edges: { color: 0xd62728, line: false, size: 3, label: 'corner points' },
  targets: { color: 0x17becf, line: false, size: 4, label: 'targets' },
  test_run: { color: 0x8c564b, line: true, label: 'test run' },
  final_run: { color: 0xe377c2, line: true, label: 'final run' },
};
const layerObjects = {};
function setLayer(what, flat) {
  const spec = layers[what];
  if (!spec) return;
  if (layerObjects[what]) scene.remove(layerObjects[what]);
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', new THREE.Float32BufferAttribute(flat, 3));
  const obj = spec.line
    ? new THREE.Line(geo, new THREE.LineBasicMaterial({ color: spec.color }))
    : new THREE.Points(geo, new THREE.PointsMaterial({ color: spec.color, size: spec.size, sizeAttenuation: false }));
  layerObjects[what] = obj;
  scene.add(obj);
}
let targetAxes = null;
function setTargetAxes(tips, axes) {
  if (targetAxes) scene.remove(targetAxes);
  const seg = [];
  for (let i = 0; i + 2 < tips.length && i + 2 < axes.length; i += 3)
    seg.push(tips[i], tips[i + 1], tips[i + 2], axes[i], axes[i + 1], axes[i + 2]);
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', new THREE.Float32BufferAttribute(seg, 3));
  targetAxes = new THREE.LineSegments(geo, new THREE.LineBasicMaterial({ color: 0x17becf }));
  scene.add(targetAxes);
}
$('legend').innerHTML = Object.values(layers)
  .map((l) => `<span><i style="background:#${l.color.toString(16).padStart(6, '0')}"></i>${l.label}</span>`)
  .join('') + '<span>trace: <b style="color:#2ca02c">on</b> / <b style="color:#d6a000">1.5</b> / <b style="color:#d62728">3 mm off</b></span>';

// The pen's trace, coloured by its distance from the task as it is drawn.
const TRACE_MAX = 60000;
const tracePos = new Float32Array(TRACE_MAX * 3), traceCol = new Float32Array(TRACE_MAX * 3);
const traceGeo = new THREE.BufferGeometry();
traceGeo.setAttribute('position', new THREE.BufferAttribute(tracePos, 3));
traceGeo.setAttribute('color', new THREE.BufferAttribute(traceCol, 3));
traceGeo.setDrawRange(0, 0);
const traceLine = new THREE.Line(traceGeo, new THREE.LineBasicMaterial({ vertexColors: true }));
traceLine.frustumCulled = false;
scene.add(traceLine);
function devColor(d) {
  if (d === null) return [0.3, 0.3, 0.3];  // a real cell: no truth to measure it against
  if (d < 0.75) return [0.17, 0.63, 0.17];
  if (d < 1.5) return [0.84, 0.63, 0.0];
  return [0.84, 0.15, 0.16];
}
function addTrace(points) {
  for (const [x, y, z, d] of points) {
    if (tt.trace >= TRACE_MAX) break;
    const k = tt.trace * 3;
    tracePos.set([x, y, z], k);
    traceCol.set(devColor(d), k);
    tt.trace++;
  }
  traceGeo.setDrawRange(0, tt.trace);
  traceGeo.attributes.position.needsUpdate = true;
  traceGeo.attributes.color.needsUpdate = true;
  traceGeo.computeBoundingSphere();
}
function clearTrace() {
  tt.trace = 0;
  traceGeo.setDrawRange(0, 0);
}

function render(now) {
  if (renderer && dirty && now - lastRender >= renderInterval) {
    dirty = false;
    lastRender = now;
    renderer.render(scene, camera);
  }
  requestAnimationFrame(render);
}
requestAnimationFrame(render);

// ---- panel ----
function message(text, error) {
  const li = document.createElement('li');
  li.textContent = text;
  if (error) li.className = 'error';
  $('messages').prepend(li);
}
function fmt(v) {
  if (typeof v === 'number')
    return Number.isInteger(v) || Math.abs(v) >= 100 ? v.toFixed(0) : v.toPrecision(3);
  return String(v);
}
function figure(name, value) {
  let row = document.querySelector(`#figures tr[data-name="${name}"]`);
  if (!row) {
    row = document.createElement('tr');
    row.dataset.name = name;
    row.innerHTML = `<td>${name}</td><td class="num"></td>`;
    $('figures').appendChild(row);
  }
  row.lastChild.textContent = fmt(value);
}

let ws = null;
function send(obj) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj));
}
function stepsList(steps) {
  const ol = $('steps');
  ol.innerHTML = '';
  for (const s of steps) {
    const li = document.createElement('li');
    li.id = 'step-' + s.id;
    li.innerHTML = `${s.label} <span class="state">—</span> <button data-step="${s.id}" disabled>Start</button>`;
    li.querySelector('button').onclick = () => send({ cmd: 'step', step: s.id });
    ol.appendChild(li);
  }
}
function stepState(step, state, m) {
  tt.steps[step] = state;
  const li = $('step-' + step);
  if (!li) return;
  li.className = state;
  li.querySelector('.state').textContent = state;
  li.querySelector('button').disabled = state !== 'waiting';
  $('review').hidden = state !== 'review';
  if (state === 'review') $('segments').textContent = m.segments;
  $('retry').hidden = !(state === 'failed' && m.can_retry);
  if (state === 'failed' && m.error) {
    $('retry-error').textContent = `${m.stage}: ${m.error}`;
    message(`step ${step} failed: ${m.error}`, true);
  }
}
$('accept').onclick = () => send({ cmd: 'accept' });
$('redo').onclick = () => { send({ cmd: 'redo' }); };
$('retry-go').onclick = () => send({ cmd: 'retry' });
$('abort').onclick = () => send({ cmd: 'abort' });
$('restart').onclick = () => send({ cmd: 'restart' });
$('stop-take').onclick = () => send({cmd: 'stop_take'});
$('attempt').onclick = () =>
    send(tt.hello && tt.hello.demonstration === 'person' ? {cmd: 'attempt'} : {
      cmd: 'attempt',
      lateral_rms_mm: Number($('lateral').value),
      speed_mm_s: Number($('speed').value)
    });

function showScore(m) {
  tt.score = m;
  $('score').hidden = false;
  if (m.score === null) {
    $('score-value').textContent = '—';
    $('hints').innerHTML = `<li>${m.error}</li>`;
    return;
  }
  $('score-value').textContent = m.score.toFixed(1);
  const rows = [['deviation max', m.deviation_max_mm, 'mm'], ['deviation mean', m.deviation_mean_mm, 'mm'],
    ['start / end left out', `${m.start_gap_mm.toFixed(1)} / ${m.end_gap_mm.toFixed(1)}`, 'mm'],
    ['speed', m.speed_mean_mm_s, 'mm/s'], ['speed varied', 100 * m.speed_cv, '%'],
    ['tilt', `${m.tilt_mean_deg.toFixed(0)} ± ${m.tilt_std_deg.toFixed(1)}`, '°'], ['pauses', m.pauses, '']];
  if (m.outcome) rows.push(['reconstructed max', m.outcome.reconstructed_max_mm, 'mm'],
                           ['executed corrected max', m.outcome.executed_corrected_max_mm, 'mm']);
  $('score-parts').innerHTML = rows.map(([n, v, u]) => `<tr><td>${n}</td><td class="num">${v === null ? '—' : fmt(v)}</td><td>${u}</td></tr>`).join('');
  $('hints').innerHTML = (m.hints.length ? m.hints : ['a clean take: nothing to mend']).map((h) => `<li>${h}</li>`).join('');
}
function showAttempts(list) {
  tt.attempts = list;
  $('attempts').innerHTML = '<tr><td>#</td><td>score</td><td>dev. max</td><td>report</td></tr>' +
    list.map((a) => `<tr><td>${a.attempt}</td><td class="num">${a.score.toFixed(1)}</td><td class="num">${a.deviation_max_mm.toFixed(2)}</td><td><a href="/out/${tt.hello.trainee}/attempt_${a.attempt}/report.html" target="_blank">html</a></td></tr>`).join('');
  const svg = $('progress');
  const n = list.length;
  const x = (i) => 20 + (n > 1 ? (260 * i) / (n - 1) : 130), y = (s) => 110 - s;
  const pts = list.map((a, i) => `${x(i)},${y(a.score)}`).join(' ');
  svg.innerHTML = `<line x1="20" y1="110" x2="280" y2="110" stroke="#999"/><line x1="20" y1="10" x2="20" y2="110" stroke="#999"/>` +
    `<text x="0" y="14" font-size="9">100</text><text x="6" y="110" font-size="9">0</text>` +
    `<polyline points="${pts}" fill="none" stroke="#1f77b4" stroke-width="2"/>` +
    list.map((a, i) => `<circle cx="${x(i)}" cy="${y(a.score)}" r="3" fill="#1f77b4"/>`).join('');
}

function frameView(flat) {
  if (!controls || flat.length < 3) return;
  const box = new THREE.Box3();
  for (let i = 0; i + 2 < flat.length; i += 3) box.expandByPoint(new THREE.Vector3(flat[i], flat[i + 1], flat[i + 2]));
  const c = box.getCenter(new THREE.Vector3());
  controls.target.copy(c);
  camera.position.set(c.x + 900, c.y - 900, c.z + 700);
}

function onMessage(m) {
  if (m.type !== 'error') dirty = true;
  switch (m.type) {
    case 'hello':
      tt.hello = m;
      $('mode').textContent = m.mode === 'train' ? '— training' : '— guided run';
      $('scenario').textContent = 'scenario: ' + m.scenario +
          (m.cell === 'real' ? ' (a real cell: the tracked bodies as axes, no model)' : '');
      $('guided').hidden = m.mode !== 'guided';
      $('train').hidden = m.mode !== 'train';
      if (m.mode === 'guided') stepsList(m.steps);
      if (m.mode === 'train') {
        $('trainee').textContent = m.trainee;
        $('hand').hidden = m.demonstration === 'person';
        $('person').hidden = m.demonstration !== 'person';
        $('lateral').value = m.operator.lateral_rms_mm;
        $('speed').value = m.operator.speed_mm_s;
      }
      break;
    case 'scene':
      for (const g of m.geoms) {
        const mesh = geomMesh(g);
        if (mesh) body(g.body).add(mesh), tt.geoms++;
      }
      for (const b of m.bodies) place(body(b[0]), b.slice(1));
      setLayer('task', m.task);
      frameView(m.task);
      break;
    case 'frame':
      tt.frames++;
      for (const b of m.bodies) place(body(b[0]), b.slice(1));
      break;
    case 'tracked': {  // a real cell: each tracked body as axes where the tracker sees it
      tt.tracked++;
      const seen = [];
      for (const [name, ...p] of m.bodies) {
        const a = trackedAxes(name);
        a.visible = p.length === 7;
        if (a.visible) place(a, p), seen.push(...p.slice(0, 3));
      }
      if (tt.tracked === 1) frameView(seen);
      break;
    }
    case 'trace':
      addTrace(m.points);
      break;
    case 'coach': {  // a hint while the pen traces: the newest first, the last five kept
      tt.coach.push(m.text);
      const li = document.createElement('li');
      li.textContent = `${m.t.toFixed(1)} s: ${m.text}`;
      const list = $('coach');
      if (list.querySelector('.quiet')) list.innerHTML = '';
      list.prepend(li);
      while (list.children.length > 5) list.lastChild.remove();
      break;
    }
    case 'data':
      tt.data[m.what] = m.points.length / 3;
      if (m.what === 'target_axes') setTargetAxes(tt.targetTips || [], m.points);
      else setLayer(m.what, m.points);
      if (m.what === 'targets') tt.targetTips = m.points;
      break;
    case 'stage':
      if (m.stage === 'teach' || m.stage === 'pen calibration')
        $('stop-take').hidden = m.state !== 'started';
      if (m.stage === 'teach' && m.state === 'started') {
        clearTrace();
        tt.coach = [];
        $('coach').innerHTML = '<li class="quiet">hints appear here as the take goes</li>';
      }
      break;
    case 'step':
      stepState(m.step, m.state, m);
      break;
    case 'result':
      for (const [k, v] of Object.entries(m.figures)) figure(k, v);
      for (const w of m.warnings) {
        const li = document.createElement('li');
        li.textContent = w;
        $('warnings').appendChild(li);
      }
      break;
    case 'run':
      tt.done = null;
      $('restart').hidden = true;
      $('attempt').disabled = true;
      for (const k of Object.keys(layerObjects)) if (k !== 'task') { scene.remove(layerObjects[k]); delete layerObjects[k]; }
      clearTrace();
      break;
    case 'done': {
      tt.done = m;
      $('restart').hidden = tt.hello && tt.hello.mode !== 'guided';
      $('attempt').disabled = false;
      const r = m.report;
      let text = `run ended (exit ${m.exit})`;
      if (r && r.metrics) {
        const f = (s) => (s && s.max_mm !== undefined ? s.max_mm.toFixed(2) : '—');
        text = `${r.pass ? 'within bounds' : r.error ? 'stopped: ' + r.error : 'a bound missed'} — reconstructed max ${f(r.metrics.reconstructed)} mm, executed corrected max ${f(r.metrics.executed_corrected)} mm`;
      }
      $('report').innerHTML = '';
      const p = document.createElement('p');
      p.textContent = text;
      $('report').appendChild(p);
      if (m.report_html) $('report').insertAdjacentHTML('beforeend', `<a href="${m.report_html}" target="_blank">report.html</a> · <a href="${m.report_json}" target="_blank">report.json</a>`);
      message(text, m.exit === 2);
      break;
    }
    case 'score':
      showScore(m);
      break;
    case 'attempts':
      showAttempts(m.list);
      break;
    case 'error':
      tt.errors.push(m.message);
      message(m.message, true);
      break;
    default:
      break;
  }
}

function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { $('status').textContent = 'connected'; $('status').className = 'ok'; };
  ws.onclose = () => {
    $('status').textContent = 'connection lost: reload when the server is back';
    $('status').className = 'bad';
  };
  ws.onmessage = (e) => onMessage(JSON.parse(e.data));
}
connect();
