// tracetwin ui in Debian's Chromium, headless, driven through the DevTools protocol
// (puppeteer-core with the system browser): a guided run from its first step to the final run
// through the page's own buttons gives the report `tracetwin run` gives; the live view moves
// while the operator demonstrates; bad messages, a step out of order and a second page are
// refused with a clear message while the run goes on; a training attempt gets a score, one
// with the pen from a NatNet tracker (the emulator) too; the CLI's report.html opens with no
// console errors and shows its verdict and bounds.
// With FAKENECT_LIB_DIR, a guided run on a real cell's drivers too (hardware/loopback.yaml
// against the twin's emulators and fakenect). Screenshots go to OUT_DIR.
// Usage: node ui_browser.mjs TRACETWIN SOURCE_DIR OUT_DIR [CHROMIUM [FAKENECT_LIB_DIR]]
import puppeteer from 'puppeteer-core';
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

const [exe, src, out, chromium = '/usr/bin/chromium', fakenect = ''] = process.argv.slice(2);
fs.rmSync(out, { recursive: true, force: true });
fs.mkdirSync(out, { recursive: true });
const scenario = path.join(src, 'scenarios/default.yaml');
const seed = '5';
const servers = [];
let browser = null;

function fail(msg) {
  console.error('FAIL: ' + msg);
  throw new Error(msg);
}
// JSON with its keys sorted (the server's JSON library orders them; report.json keeps its own).
const canonical = (v) => JSON.stringify(v, (k, x) => (x && typeof x === 'object' && !Array.isArray(x)
  ? Object.fromEntries(Object.keys(x).sort().map((key) => [key, x[key]])) : x));
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function until(what, fn, seconds = 240) {
  const end = Date.now() + seconds * 1000;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) fail('timed out waiting for ' + what);
    await sleep(100);
  }
}
// A screenshot is an artifact for people, not a verdict: one the software-rendered browser does
// not deliver in time is left out with a note.
async function shot(page, name) {
  const t = new Promise((r) => setTimeout(() => r('timed out'), 45000));
  const r = await Promise.race([page.screenshot({ path: path.join(out, name), captureBeyondViewport: false })
    .then(() => 'ok', (e) => e.message), t]);
  if (r !== 'ok') console.log(`note: screenshot ${name} not taken (${r})`);
}
async function startUi(name, extra, scn = scenario, seeded = true, env = {}) {
  const ready = path.join(out, name + '.ready');
  const log = fs.openSync(path.join(out, name + '.log'), 'w');
  // Twice real time while the operator demonstrates: the live view gets its frames (one per
  // 33 ms of wall time) whatever the twin's own speed; the other stages run as fast as they can.
  const p = spawn(exe, ['ui', scn, ...(seeded ? ['--seed', seed] : []), '--port', '0', '--speed', '2',
    '--out', path.join(out, name), '--ready-file', ready, ...extra],
  { stdio: ['ignore', log, log], env: { ...process.env, ...env } });
  const exited = new Promise((r) => p.on('exit', (code, sig) => r({ code, sig })));
  servers.push(p);
  await until(name + ' to listen', () => fs.existsSync(ready), 60);
  return { url: fs.readFileSync(ready, 'utf8').trim(), proc: p, exited };
}
async function openPage(url, name) {
  const page = await browser.newPage();
  await page.setViewport({ width: 1200, height: 750 });
  const problems = [];
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`${name} console: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`${name} page error: ${e.message}`));
  page.on('requestfailed', (r) => problems.push(`${name} request failed: ${r.url()}`));
  // Two frames a second: the software renderer shares two cores with the twin.
  await page.goto(url + '?fps=2', { waitUntil: 'load' });
  await until(name + ' hello', () => page.evaluate(() => window.tt && window.tt.hello !== null));
  return { page, problems };
}
const tt = (page, expr, ...args) => page.evaluate(expr, ...args);
// The page's own button, clicked as its handler sees a click (a synthetic mouse click waits on
// scrolling and hit-testing that a software-rendered headless page can starve).
async function press(page, selector) {
  const ok = await page.evaluate((s) => {
    const b = document.querySelector(s);
    if (!b || b.disabled || b.offsetParent === null) return false;
    b.click();
    return true;
  }, selector);
  if (!ok) fail(`button ${selector} is missing, hidden or disabled`);
}

// An attempt the person stops from the page while the pen is on the task: the rest of the task
// is left out, and the score says so (the full attempts leave none out).
async function stoppedAttempt(page, k) {
  await press(page, '#attempt');
  await until('the attempt to start', () => tt(page, () => window.tt.done === null), 30);
  await until('the trace to be under way', () => tt(page, () => window.tt.trace > 300), 120);
  await press(page, '#stop-take');
  await until(`stopped attempt ${k}'s score`, () => tt(page, (n) => window.tt.attempts.length === n, k), 300);
  const s = await tt(page, () => window.tt.score);
  if (!(s.end_gap_mm > 10) || !(s.coverage < 0.95))
    fail(`a take stopped midway left out ${s.end_gap_mm} mm, coverage ${s.coverage}`);
  if (!(await tt(page, () => document.getElementById('stop-take').hidden))) fail('stop shown after the take');
  return s;
}

async function main() {
  // The CLI's run of the same scenario and seed: the guided run must report the same.
  const cli = spawnSync(exe, ['run', scenario, '--seed', seed, '--out', path.join(out, 'cli')],
    { encoding: 'utf8' });
  if (cli.status !== 0 && cli.status !== 1) fail('tracetwin run: ' + cli.stderr);
  const cliReport = JSON.parse(fs.readFileSync(path.join(out, 'cli/report.json'), 'utf8'));

  browser = await puppeteer.launch({
    executablePath: chromium,
    headless: true,
    protocolTimeout: 120000,
    args: ['--no-sandbox', '--headless=new', '--use-gl=angle', '--use-angle=swiftshader',
      '--enable-unsafe-swiftshader', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run', '--disable-quic'],
    userDataDir: fs.mkdtempSync(path.join(out, 'profile-')),
  });

  // ---- guided run ----
  const g = await startUi('guided', []);
  const { page, problems } = await openPage(g.url, 'guided');
  await until('the scene', () => tt(page, () => window.tt.geoms > 10));
  await until('the first step to wait', () => tt(page, () => window.tt.steps.calibrate === 'waiting'));
  await shot(page, 'guided_start.png');

  // Bad input from another connection: each refused with a message, the server goes on.
  const refusals = await page.evaluate(() => new Promise((resolve) => {
    const got = [];
    const w = new WebSocket(`ws://${location.host}/ws`);
    w.onmessage = (e) => {
      const m = JSON.parse(e.data);
      if (m.type === 'error') got.push(m.message);
      if (got.length === 6) { w.close(); resolve(got); }
    };
    w.onopen = () => {
      w.send('not json at all');
      w.send('{"cmd": "fly"}');
      w.send(new Uint8Array([1, 2, 3]));
      w.send('{"cmd": "step", "step": "scan"}');
      w.send('{"cmd": "step"}');
      w.send('{"cmd": "stop_take"}');
    };
    setTimeout(() => resolve(got), 10000);
  }));
  const want = ['not a JSON object', "unknown command 'fly'", 'binary messages', "step 'scan' is not next: next is 'calibrate'",
    'step needs "step"', 'no take is being recorded now'];
  for (const w of want)
    if (!refusals.some((r) => r.includes(w))) fail(`no refusal '${w}' in ${JSON.stringify(refusals)}`);

  const order = ['calibrate', 'teach', 'scan', 'fuse', 'program', 'test', 'correct', 'final'];
  for (const step of order) {
    await until(`step ${step} to wait`, () => tt(page, (s) => window.tt.steps[s] === 'waiting', step));
    await press(page, `button[data-step="${step}"]`);
    if (step === 'teach') {
      // The live view moves and the trace grows while the operator demonstrates.
      const f0 = await tt(page, () => window.tt.frames);
      await until('the trace', () => tt(page, () => window.tt.trace > 50));
      await until('frames', () => tt(page, (f) => window.tt.frames > f + 5, f0));
      // A second page observes: it cannot drive while the run goes on.
      const second = await openPage(g.url, 'second');
      const said = await second.page.evaluate(() => new Promise((resolve) => {
        const w = new WebSocket(`ws://${location.host}/ws`);
        w.onmessage = (e) => { const m = JSON.parse(e.data); if (m.type === 'error') resolve(m.message); };
        w.onopen = () => w.send('{"cmd": "step", "step": "scan"}');
        setTimeout(() => resolve(''), 10000);
      }));
      if (!said.includes('this page observes') && !said.includes('is not next'))
        fail('the second page was not refused: ' + said);
      problems.push(...second.problems);
      await until('the review', () => tt(page, () => window.tt.steps.teach === 'review'), 300);
      await shot(page, 'guided_review.png');
      await press(page, '#accept');
    }
    if (step === 'fuse') await until('the fused path', () => tt(page, () => window.tt.data.reconstructed > 10));
  }
  const done = await until('the run to end', () => tt(page, () => window.tt.done), 300);
  await sleep(500);
  await shot(page, 'guided_done.png');
  if (!done.report) fail('no report at the end');
  for (const k of ['demonstrated', 'reconstructed', 'executed_initial', 'executed_corrected', 'orientation']) {
    const a = canonical(done.report.metrics[k]), b = canonical(cliReport.metrics[k]);
    if (a !== b) fail(`metrics.${k} differ from tracetwin run's:\n${a}\n${b}`);
  }
  if (done.report.pass !== cliReport.pass) fail('pass differs from tracetwin run');
  const stages = await tt(page, () => Object.keys(window.tt.steps).length);
  if (stages !== order.length) fail(`${stages} steps seen`);
  if (problems.length) fail(problems.join('\n'));
  g.proc.kill('SIGTERM');
  const ge = await g.exited;
  if (ge.code !== 0) fail(`the guided server exited ${ge.code} ${ge.sig}`);

  // ---- a demonstration redone from its review: teach waits again and is taken anew ----
  const r = await startUi('redo', []);
  const rp = await openPage(r.url, 'redo');
  for (const step of ['calibrate', 'teach']) {
    await until(`redo: ${step} to wait`, () => tt(rp.page, (s) => window.tt.steps[s] === 'waiting', step));
    await press(rp.page, `button[data-step="${step}"]`);
  }
  await until('redo: the review', () => tt(rp.page, () => window.tt.steps.teach === 'review'), 300);
  await press(rp.page, '#redo');
  await until('redo: teach to wait again', () => tt(rp.page, () => window.tt.steps.teach === 'waiting'), 60);
  await press(rp.page, 'button[data-step="teach"]');
  await until('redo: the second trace', () => tt(rp.page, () => window.tt.trace > 50), 120);
  await until('redo: the second review', () => tt(rp.page, () => window.tt.steps.teach === 'review'), 300);
  if (rp.problems.length) fail(rp.problems.join('\n'));
  r.proc.kill('SIGTERM');
  const re = await r.exited;
  if (re.code !== 0) fail(`the redo server exited ${re.code} ${re.sig}`);
  const stopped = JSON.parse(fs.readFileSync(path.join(out, 'redo/report.json'), 'utf8'));
  const teaches = stopped.stages.filter((s) => s.name === 'teach').length;
  if (teaches !== 2) fail(`the redone run taught ${teaches} times`);

  // ---- training ----
  const t = await startUi('train', ['--train', '--trainee', 'alice']);
  const tr = await openPage(t.url, 'train');
  await until('the train panel', () => tt(tr.page, () => window.tt.hello.mode === 'train'));
  const scores = [], coached = [];
  for (const lateral of ['3', '0.3']) {
    await tr.page.evaluate((v) => { document.getElementById('lateral').value = v; }, lateral);
    await press(tr.page, '#attempt');
    await until('the attempt to start', () => tt(tr.page, () => window.tt.done === null), 30);
    await until('the trace', () => tt(tr.page, () => window.tt.trace > 50), 120);
    const n = scores.length + 1;
    await until(`attempt ${n}'s score`, () => tt(tr.page, (k) => window.tt.attempts.length === k, n), 300);
    const s = await tt(tr.page, () => window.tt.score);
    if (typeof s.score !== 'number' || !Array.isArray(s.hints) || !s.series) fail('a score without figures');
    // A hand 3 mm off on average leaves the task by more than the 1.5 mm a hint is said at, and
    // is told so while it traces.
    const coach = await tt(tr.page, () => window.tt.coach);
    if (lateral === '3' && !coach.some((h) => h.includes('mm off the task')))
      fail(`no live hint while a 3 mm hand traced: ${JSON.stringify(coach)}`);
    coached.push(coach.length);
    scores.push(s.score);
  }
  await shot(tr.page, 'training.png');
  if (!(scores[1] > scores[0])) fail(`the careful attempt did not score better: ${scores}`);
  await stoppedAttempt(tr.page, 3);
  if (tr.problems.length) fail(tr.problems.join('\n'));
  t.proc.kill('SIGTERM');
  await t.exited;

  // ---- training with the real pen: a person at a NatNet tracker (the emulator's hand) ----
  {
    const ready = path.join(out, 'natnet.ready');
    const log = fs.openSync(path.join(out, 'natnet.log'), 'w');
    const nn = spawn(exe, ['serve', 'natnet', scenario, '--speed', '2', '--port', '41710',
      '--ready-file', ready], { stdio: ['ignore', log, log] });
    servers.push(nn);
    await until('the NatNet emulator to listen', () => fs.existsSync(ready), 60);
    const pu = await startUi('person', ['--train', '--trainee', 'bob', '--set',
      'devices.tracker.real.command_port=41710'], path.join(src, 'scenarios/hardware/real_pen.yaml'));
    const pp = await openPage(pu.url, 'person');
    const panel = await tt(pp.page, () => ({ demo: window.tt.hello.demonstration,
      hand: document.getElementById('hand').hidden, person: document.getElementById('person').hidden }));
    if (panel.demo !== 'person' || !panel.hand || panel.person)
      fail('the real pen\'s panel: ' + JSON.stringify(panel));
    await press(pp.page, '#attempt');
    await until('the real pen\'s trace', () => tt(pp.page, () => window.tt.trace > 50), 120);
    await until('the real pen\'s score', () => tt(pp.page, () => window.tt.attempts.length === 1), 300);
    const s = await tt(pp.page, () => window.tt.score);
    if (typeof s.score !== 'number' || !(s.coverage > 0.9)) fail('the real pen\'s score: ' + JSON.stringify(s));
    await shot(pp.page, 'training_real_pen.png');
    await stoppedAttempt(pp.page, 2);  // Motive's take stopped from the page (StopRecording)
    if (pp.problems.length) fail(pp.problems.join('\n'));
    pu.proc.kill('SIGTERM');
    await pu.exited;
    nn.kill('SIGTERM');
  }
  // ---- a guided run on a real cell's drivers: NatNet, libfreenect (fakenect), MotoROS ----
  if (fakenect) {
    // The Kinect's frames as the twin captured them on the same scenario and seed (as
    // tests/e2e_loopback.sh does: the run asks for them in the same order).
    const kin = path.join(out, 'kinect');
    const d = spawnSync(exe, ['dump', 'fakenect', scenario, kin, '--set',
      'calibration.tool.body_tcp_xyz_mm=[0,0,200]'], { encoding: 'utf8' });
    if (d.status !== 0) fail('dump fakenect: ' + d.stderr);
    const ready = path.join(out, 'cell.ready');
    const log = fs.openSync(path.join(out, 'cell.log'), 'w');
    const cell = spawn(exe, ['serve', 'cell', scenario, '--speed', '8', '--port', '41810',
      '--motion-port', '40340', '--state-port', '40341', '--ready-file', ready], { stdio: ['ignore', log, log] });
    servers.push(cell);
    await until('the emulated cell to listen', () => fs.existsSync(ready), 60);
    const ru = await startUi('real', ['--set', 'devices.tracker.command_port=41810', '--set',
      'devices.robot.motion_port=40340', '--set', 'devices.robot.state_port=40341'],
    path.join(src, 'scenarios/hardware/loopback.yaml'), false, { LD_LIBRARY_PATH: fakenect, FAKENECT_PATH: kin });
    const rp = await openPage(ru.url, 'real');
    if ((await tt(rp.page, () => window.tt.hello.cell)) !== 'real') fail('the real cell is not said to be one');
    for (const step of order) {
      await until(`real: step ${step} to wait`, () => tt(rp.page, (s) => window.tt.steps[s] === 'waiting', step), 300);
      await press(rp.page, `button[data-step="${step}"]`);
      if (step === 'teach') {
        // The tracked bodies move and the pen's trace grows (grey: no truth to measure it by).
        const f0 = await tt(rp.page, () => window.tt.tracked);
        await until('real: the trace', () => tt(rp.page, () => window.tt.trace > 50), 120);
        await until('real: tracked frames', () => tt(rp.page, (f) => window.tt.tracked > f + 5, f0));
        await until('real: the review', () => tt(rp.page, () => window.tt.steps.teach === 'review'), 300);
        await press(rp.page, '#accept');
      }
    }
    const rd = await until('the real cell\'s run to end', () => tt(rp.page, () => window.tt.done), 600);
    await shot(rp.page, 'guided_real_cell.png');
    if (!rd.report || rd.exit === 2) fail('the real cell\'s guided run: ' + JSON.stringify(rd.report && rd.report.error));
    const sc = rd.report.metrics.self_consistency;
    if (!sc || !sc.corrected || !(sc.corrected.points > 100)) fail('no self-consistency: ' + JSON.stringify(sc));
    if (rp.problems.length) fail(rp.problems.join('\n'));
    ru.proc.kill('SIGTERM');
    await ru.exited;
    cell.kill('SIGTERM');
    fs.rmSync(kin, { recursive: true, force: true });  // some 500 MB of depth frames
  }

  // ---- the CLI's report.html: no console errors, the verdict banner, every bound ----
  {
    const rp = await browser.newPage();
    const errs = [];
    rp.on('console', (m) => { if (m.type() === 'error') errs.push(m.text()); });
    rp.on('pageerror', (e) => errs.push(e.message));
    await rp.goto('file://' + path.resolve(out, 'cli/report.html'), { waitUntil: 'load', timeout: 120000 });
    const v = await rp.evaluate(() => {
      const b = document.getElementById('verdict');
      const names = (id) => ((document.getElementById(id) || {}).data || []).map((d) => d.name || d.type);
      return { text: b ? b.textContent : null, cls: b ? b.className : null,
               rows: document.querySelectorAll('#bounds tr').length - 1,
               v3d: names('v3d'), stages: (document.getElementById('stages') || {}).data,
               program: (document.getElementById('program') || {}).textContent || '',
               outputs: [...document.querySelectorAll('#outputs a')].map((a) => a.getAttribute('href')),
               run: (document.getElementById('run') || {}).textContent || '' };
    });
    await shot(rp, 'report_html.png');
    if (errs.length) fail('report.html console: ' + errs.join('; '));
    if (v.cls !== (cliReport.pass ? 'pass' : 'fail')) fail('report.html verdict: ' + JSON.stringify(v));
    if (v.rows !== Object.keys(cliReport.expect).length) fail(`report.html shows ${v.rows} bounds`);
    // The 3D view holds the workpiece, the scanner's views and the robot base beside the paths;
    // the stage-time chart one bar a stage; the program listing; a link to every output file.
    for (const n of ['workpiece', 'scanner views (optical axis)', 'robot base (x, y, z)', 'executed corrected'])
      if (!v.v3d.includes(n)) fail(`report.html 3D view lacks '${n}': ${v.v3d}`);
    if (!v.stages || v.stages[0].y.length !== cliReport.stages.length) fail('report.html: no stage-time chart');
    if (!v.program.startsWith('/JOB')) fail('report.html: no program listing');
    for (const f of ['report.json', 'TT_FINAL.JBI', 'cloud.ply'])
      if (!v.outputs.includes(f)) fail(`report.html: no link to ${f}`);
    if (!/tracetwin \d+\.\d+\.\d+, .* UTC: tracetwin run /.test(v.run)) fail(`report.html: no version, date or command: ${v.run}`);
    await rp.close();
  }

  console.log(`ok: guided run = tracetwin run (seed ${seed}); refusals: ${refusals.length}; training scores ${scores.map((s) => s.toFixed(1))}, live hints ${coached}`);
}

main()
  .then(async () => { if (browser) await browser.close(); process.exit(0); })
  .catch(async (e) => {
    console.error(e.stack || e);
    for (const p of servers) p.kill('SIGKILL');
    if (browser) await browser.close().catch(() => {});
    process.exit(1);
  });
