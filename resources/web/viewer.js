// mapfuse viewer: draws one output folder served by `mapfuse view` / `mapfuse serve --http`
// (docs/viewer.md). three.js r111 (Debian libjs-three) is loaded as the global THREE.
'use strict';

// Milestones of the first load: performance marks (ms since navigation start), each set once;
// `mapfuse bench view` reads them (docs/viewer.md, "Tests and the benchmark").
function mark(name) {
  if (performance.getEntriesByName(name, 'mark').length === 0) performance.mark(name);
}
mark('script');  // three.js, OrbitControls and this file downloaded and compiled

const viewer = (() => {
  const state = {
    parts: {},          // last /api/version parts seen
    report: {},
    robots: [],         // /api/trajectories robots
    links: [],
    hidden: new Set(),  // robot names switched off
    up: new THREE.Vector3(0, 0, 1),
    box: null,          // {c: Vector3, h: Vector3} of the map
    pointsShown: 0,
    pointsTotal: 0,
    version: '',       // last /api/version version seen
    refreshes: 0,
    chunks: new Map(),     // map chunk id -> THREE.Points
    materials: new Map(),  // robot name -> its chunks' material
    mapVersion: '',        // the map version the page holds (deltas start from it)
    mapDeltas: 0,          // deltas applied
    mapBytes: 0,           // map payload bytes received
  };

  // The first answers: the map asked for by index.html, the rest here, before the renderer is
  // made (SwiftShader's context takes a while); each is used once.
  const prefetched = window.mapfusePrefetch || {};
  function once(key, ask) {
    const p = prefetched[key];
    delete prefetched[key];
    return p || ask();
  }

  for (const k of ['version', 'report', 'trajectories', 'links', 'scene']) {
    if (prefetched[k]) continue;
    prefetched[k] = fetch('api/' + k, {cache: 'no-store'}).then((r) => {
      if (!r.ok) throw new Error('/api/' + k + ': HTTP ' + r.status);
      return r.json();
    }).then((j) => {
      mark(k + '_received');
      return j;
    });
    prefetched[k].catch(() => {});  // the error is seen where the answer is taken
  }

  const container = document.getElementById('view');
  // preserveDrawingBuffer: the Save PNG button reads the canvas after it was presented.
  const renderer = new THREE.WebGLRenderer({antialias: false, preserveDrawingBuffer: true});
  renderer.setPixelRatio(1);
  renderer.setClearColor(0x1e2329, 1);
  container.appendChild(renderer.domElement);
  mark('webgl_context');
  // Software WebGL (SwiftShader) on a loaded machine can lose its context. three.js keeps the
  // geometry on the page and uploads it again once the browser restores the context (it calls
  // preventDefault, which asks for that); the page then draws again by itself.
  const contextState = {losses: 0, restores: 0, waiting: []};
  renderer.domElement.addEventListener('webglcontextlost', (e) => {
    e.preventDefault();
    document.getElementById('status').dataset.contextLosses = String(++contextState.losses);
  });
  renderer.domElement.addEventListener('webglcontextrestored', () => {
    document.getElementById('status').dataset.contextRestores = String(++contextState.restores);
    renderQueued = false;
    requestRender();
    for (const ok of contextState.waiting.splice(0)) ok();
  });
  function contextRestored() {
    return renderer.getContext().isContextLost()
        ? new Promise((ok) => contextState.waiting.push(ok)) : null;
  }
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(60, 1, 0.01, 1000);
  let controls = null;
  const mapGroup = new THREE.Group();
  const trajGroup = new THREE.Group();
  const linkGroup = new THREE.Group();
  scene.add(mapGroup, trajGroup, linkGroup);

  // No frame is drawn until the first load is complete: with software WebGL each frame of a
  // million points costs hundreds of milliseconds, and half-loaded frames only delay the first.
  let renderQueued = false, holdFrames = true;
  function requestRender() {
    if (renderQueued || holdFrames) return;
    renderQueued = true;
    requestAnimationFrame(() => {
      renderQueued = false;
      renderer.render(scene, camera);
      const s = document.getElementById('status');
      s.dataset.frames = String(Number(s.dataset.frames || 0) + 1);
    });
  }

  function resize() {
    const w = container.clientWidth, h = container.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    // The side panel covers the right: the view's centre is the middle of what stays visible.
    const panel = document.getElementById('panel').offsetWidth;
    camera.setViewOffset(w, h, panel < w / 2 ? panel / 2 : 0, 0, w, h);
    camera.updateProjectionMatrix();
    requestRender();
  }
  window.addEventListener('resize', resize);

  // OrbitControls (r111) takes its up axis from camera.up when it is made: remade when up changes.
  function makeControls() {
    if (controls) controls.dispose();
    camera.up.copy(state.up);
    controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.screenSpacePanning = true;
    controls.addEventListener('change', requestRender);
  }

  // What the presets frame: the map's box and every robot's path.
  function sceneBox() {
    const b = new THREE.Box3().setFromObject(trajGroup);
    if (state.box) {
      b.expandByPoint(state.box.c.clone().sub(state.box.h));
      b.expandByPoint(state.box.c.clone().add(state.box.h));
    }
    return b;
  }
  function sceneCentre() {
    const b = sceneBox();
    return b.isEmpty() ? new THREE.Vector3() : b.getCenter(new THREE.Vector3());
  }
  function sceneRadius() {
    const b = sceneBox();
    return b.isEmpty() ? 5 : Math.max(b.getSize(new THREE.Vector3()).length() / 2, 0.5);
  }
  // A horizontal direction: perpendicular to up, as close to the map's x axis as it can be.
  function horizontal() {
    const x = new THREE.Vector3(1, 0, 0);
    if (Math.abs(x.dot(state.up)) > 0.9) x.set(0, 1, 0);
    return x.sub(state.up.clone().multiplyScalar(x.dot(state.up))).normalize();
  }

  function preset(kind) {
    const c = sceneCentre(), r = sceneRadius();
    const dist = r / Math.tan((camera.fov * Math.PI) / 360) * 1.05;
    const h = horizontal();
    let dir;
    if (kind === 'top') {
      // Straight down the up axis (a hair off it, so the orbit's pole is not hit).
      dir = state.up.clone().add(h.clone().multiplyScalar(-0.001)).normalize();
    } else {
      dir = state.up.clone().multiplyScalar(0.8).add(h.clone().multiplyScalar(-1)).normalize();
    }
    camera.position.copy(c.clone().add(dir.multiplyScalar(dist)));
    camera.near = Math.max(dist / 1000, 0.005);
    camera.far = dist * 10 + r * 10;
    camera.updateProjectionMatrix();
    controls.target.copy(c);
    controls.update();
    requestRender();
  }

  async function getJson(path) {
    const res = await fetch(path, {cache: 'no-store'});
    if (!res.ok) throw new Error(path + ': HTTP ' + res.status);
    return res.json();
  }

  // /api/map: docs/formats.md, "Viewer map payload" (MFMAP03): chunks of points (one block of
  // space and one robot each), four components a point, so WebGL takes the arrays as they are.
  function parseMap(buf) {
    const dv = new DataView(buf);
    const magic = String.fromCharCode(...new Uint8Array(buf, 0, 7));
    if (magic !== 'MFMAP03') throw new Error('/api/map: not a map payload');
    const n = dv.getUint32(8, true), total = dv.getUint32(12, true), m = dv.getUint32(40, true);
    const lo = [0, 1, 2].map((a) => dv.getFloat32(16 + 4 * a, true));
    const hi = [0, 1, 2].map((a) => dv.getFloat32(28 + 4 * a, true));
    const index = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 44, m)));
    return {
      n, total, index,
      c: new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2),
      h: new THREE.Vector3((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, (hi[2] - lo[2]) / 2),
      positions: new Int16Array(buf, 44 + m, 4 * n),
      colors: new Uint8Array(buf, 44 + m + 8 * n, 4 * n),
    };
  }

  function disposeChildren(group) {
    for (const o of group.children) {
      if (o.geometry) o.geometry.dispose();
      if (o.material) o.material.dispose();
    }
    group.remove(...group.children);
  }

  // One material per robot (its chunks share it): "colour by robot" changes one object each.
  function mapMaterial(robot) {
    if (!state.materials.has(robot)) {
      state.materials.set(robot, new THREE.PointsMaterial(
          {size: 2, sizeAttenuation: false, vertexColors: THREE.VertexColors}));
    }
    return state.materials.get(robot);
  }

  function fetchMap() {
    const since = state.mapVersion ? '?since=' + encodeURIComponent(state.mapVersion) : '';
    return fetch('api/map' + since, {cache: 'no-store'}).then((res) => {
      if (!res.ok) throw new Error('/api/map: HTTP ' + res.status);
      return res.arrayBuffer();
    });
  }

  // The map, whole or as a delta from the version the page holds (its chunks named in "keep"
  // stay, the others go, the payload's are added).
  async function loadMap() {
    let buf = await once('map', fetchMap);
    let m = parseMap(buf);
    if (m.index.base && m.index.base !== state.mapVersion) {
      state.mapVersion = '';  // a delta from a version this page does not hold: the whole map
      buf = await fetchMap();
      m = parseMap(buf);
    }
    mark('map_parsed');
    const keep = new Set(m.index.keep);
    for (const [id, o] of state.chunks) {
      if (keep.has(id)) continue;
      o.geometry.dispose();
      mapGroup.remove(o);
      state.chunks.delete(id);
    }
    // Each chunk's arrays are views of the one buffer, handed to WebGL as they are: normalised
    // int16 positions (the object's position and scale put [-1, 1] on the chunk's block) and
    // uint8 colours.
    let start = 0;
    for (const c of m.index.chunks) {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(
          m.positions.subarray(4 * start, 4 * (start + c.count)), 4, true));
      g.setAttribute('color', new THREE.BufferAttribute(
          m.colors.subarray(4 * start, 4 * (start + c.count)), 4, true));
      start += c.count;
      const pts = new THREE.Points(g, mapMaterial(c.robot));
      pts.frustumCulled = false;
      pts.position.set(c.centre[0], c.centre[1], c.centre[2]);
      pts.scale.setScalar(c.half);
      pts.userData = {robot: c.robot, count: c.count, id: c.id};
      const old = state.chunks.get(c.id);
      if (old) {
        old.geometry.dispose();
        mapGroup.remove(old);
      }
      state.chunks.set(c.id, pts);
      mapGroup.add(pts);
    }
    if (m.index.base) ++state.mapDeltas;
    state.mapVersion = m.index.version;
    state.pointsShown = 0;
    for (const o of state.chunks.values()) state.pointsShown += o.userData.count;
    state.pointsTotal = m.total;
    state.mapBytes += buf.byteLength;
    const s = document.getElementById('status');
    // With the version, so that a reader who sees the new version sees its point count too.
    s.dataset.points = String(state.pointsShown);
    s.dataset.mapVersion = state.mapVersion;
    s.dataset.mapDeltas = String(state.mapDeltas);
    s.dataset.mapBytes = String(state.mapBytes);
    applyMapColours();
    mark('map_built');
    const first = state.box === null;
    state.box = {c: m.c, h: m.h};
    if (first && controls) preset('perspective');
  }

  function robotVisible(name) { return !state.hidden.has(name); }
  function robotColour(name) {
    const r = state.robots.find((x) => x.name === name);
    return r ? r.color : null;
  }

  // "colour by robot": each robot's points in its colour instead of the map's own colours.
  function applyMapColours() {
    const byRobot = document.getElementById('colour-by-robot').checked;
    for (const [robot, mat] of state.materials) {
      const c = byRobot ? robotColour(robot) : null;
      const vc = c ? THREE.NoColors : THREE.VertexColors;
      if (mat.vertexColors !== vc) mat.needsUpdate = true;
      mat.vertexColors = vc;
      mat.color.set(c || 0xffffff);
    }
    requestRender();
  }

  async function loadTrajectories() {
    const j = await once('trajectories', () => getJson('api/trajectories'));
    state.robots = j.robots;
    disposeChildren(trajGroup);
    for (const r of state.robots) {
      if (r.poses.length === 0) continue;
      const xyz = new Float32Array(3 * r.poses.length);
      r.poses.forEach((p, i) => xyz.set([p[1], p[2], p[3]], 3 * i));
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(xyz, 3));
      // Paths and links are drawn over the map (no depth test): a robot inside a room stays seen.
      const line = new THREE.Line(g, new THREE.LineBasicMaterial(
          {color: r.color, depthTest: false}));
      line.renderOrder = 1;
      line.userData.robot = r.name;
      // The latest pose: where the robot is now.
      const gm = new THREE.BufferGeometry();
      gm.setAttribute('position', new THREE.BufferAttribute(xyz.slice(xyz.length - 3), 3));
      const marker = new THREE.Points(gm, new THREE.PointsMaterial(
          {color: r.color, size: 10, sizeAttenuation: false, depthTest: false}));
      marker.renderOrder = 2;
      marker.userData.robot = r.name;
      trajGroup.add(line, marker);
    }
    applyMapColours();
    applyVisibility();
  }

  function robotOfNode(node) {  // "r2:17" -> robot name
    const id = parseInt(node.slice(1), 10);
    const r = state.robots.find((x) => x.id === id);
    return r ? r.name : null;
  }

  async function loadLinks() {
    const j = await once('links', () => getJson('api/links'));
    state.links = j.links;
    disposeChildren(linkGroup);
    for (const accepted of [true, false]) {
      const ls = state.links.filter((l) => l.accepted === accepted);
      if (ls.length === 0) continue;
      const xyz = new Float32Array(6 * ls.length);
      ls.forEach((l, i) => xyz.set([...l.a, ...l.b], 6 * i));
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(xyz, 3));
      const seg = new THREE.LineSegments(g, new THREE.LineBasicMaterial(
          {color: accepted ? 0xffe119 : 0x808080, depthTest: false}));
      seg.renderOrder = 1;
      seg.userData.robots = ls.map((l) => [robotOfNode(l.observer), robotOfNode(l.observed)]);
      linkGroup.add(seg);
    }
    document.getElementById('status').dataset.links = String(state.links.length);
    applyVisibility();
  }

  function applyScene(j) {
    const up = new THREE.Vector3(j.up[0], j.up[1], j.up[2]).normalize();
    const changed = !controls || up.distanceTo(state.up) > 1e-6;
    state.up.copy(up);
    const info = document.getElementById('up-info');
    info.textContent = 'up (' + j.up_source + '): ' + j.up.map((v) => v.toFixed(3)).join(', ');
    info.dataset.upSource = j.up_source;
    if (changed) {
      makeControls();
      preset('perspective');
    }
  }

  function applyVisibility() {
    for (const o of trajGroup.children) o.visible = robotVisible(o.userData.robot);
    const showLinks = document.getElementById('show-links').checked;
    // A link is drawn while both of its robots are.
    for (const o of linkGroup.children)
      o.visible = showLinks && o.userData.robots.every((p) => p.every((n) => !n || robotVisible(n)));
    mapGroup.visible = document.getElementById('show-map').checked;
    // A robot's points go with it; points of no known robot stay.
    for (const o of mapGroup.children) o.visible = !o.userData.robot || robotVisible(o.userData.robot);
    let drawn = 0;
    if (mapGroup.visible) for (const o of mapGroup.children) if (o.visible) drawn += o.userData.count;
    document.getElementById('status').dataset.pointsDrawn = String(drawn);
    requestRender();
  }

  // ---- report: the robot table, groups, accuracy ----
  function sumBytes(sent) {
    if (!sent || typeof sent !== 'object') return null;
    let s = 0;
    for (const k of Object.keys(sent)) s += sent[k].bytes || 0;
    return s;
  }
  // A finished run's report.json and a live one name the counters differently (docs/viewer.md).
  function first(...vs) { return vs.find((v) => v !== undefined && v !== null); }
  function robotRow(r, rep) {
    const slam = r.slam || {};
    const net = ((rep.network || {}).robots || []).find((x) => x.robot === r.id);
    const links = first(r.links && typeof r.links === 'object' ? r.links.links_found : r.links,
                        r.links_uploaded);
    const bytes = first(net ? net.upload_bytes : undefined, sumBytes(r.bytes_sent),
                        typeof r.bytes === 'number' ? r.bytes : undefined);
    return {
      frames: first(r.frames_read, r.frames),
      keyframes: first(slam.keyframes, r.keyframes, r.keyframes_uploaded),
      links,
      lost: first(slam.lost, r.lost, r.frames_lost),
      bytes,
      lag: first(r.lag_s, net ? net.lag_s : undefined),
    };
  }
  function cell(v) { return v === undefined || v === null ? '—' : String(v); }

  function renderReport() {
    const rep = state.report;
    const tbody = document.querySelector('#robots tbody');
    tbody.textContent = '';
    const robots = Array.isArray(rep.robots) ? rep.robots : [];
    robots.forEach((r, i) => {
      const t = state.robots.find((x) => x.name === r.name);
      const color = t ? t.color : '#ccc';
      const tr = document.createElement('tr');
      tr.dataset.robot = r.name;
      const show = document.createElement('td');
      const box = document.createElement('input');
      box.type = 'checkbox';
      box.checked = robotVisible(r.name);
      box.className = 'robot-toggle';
      box.addEventListener('change', () => {
        if (box.checked) state.hidden.delete(r.name); else state.hidden.add(r.name);
        applyVisibility();
      });
      show.appendChild(box);
      tr.appendChild(show);
      const name = document.createElement('td');
      name.innerHTML = '<span class="swatch"></span>';
      name.firstChild.style.background = color;
      name.appendChild(document.createTextNode(r.name));
      tr.appendChild(name);
      const row = robotRow(r, rep);
      for (const f of ['frames', 'keyframes', 'links', 'lost', 'bytes', 'lag']) {
        const td = document.createElement('td');
        td.dataset.field = f;
        const v = row[f];
        td.textContent = f === 'lag' && typeof v === 'number' ? v.toFixed(2) : cell(v);
        tr.appendChild(td);
      }
      tbody.appendChild(tr);
    });
    const groups = document.getElementById('groups');
    groups.textContent = '';
    const nameOf = (id) => { const r = robots.find((x) => x.id === id); return r ? r.name : 'r' + id; };
    ((rep.fusion || {}).groups || []).forEach((g, i) => {
      const li = document.createElement('li');
      li.className = 'group';
      li.textContent = 'group ' + (i + 1) + ': ' + g.robots.map(nameOf).join(', ');
      groups.appendChild(li);
    });
    const acc = document.getElementById('accuracy');
    acc.textContent = '';
    const add = (label, ate) => {
      if (!ate || !ate.translation_m) return;
      const li = document.createElement('li');
      li.className = 'ate';
      li.dataset.rmse = String(ate.translation_m.rmse);
      li.textContent = label + ' ATE ' + (ate.translation_m.rmse * 100).toFixed(2) + ' cm RMSE';
      acc.appendChild(li);
    };
    for (const [k, v] of Object.entries(rep.accuracy || {})) add(k + ' (joint)', v.ate_joint);
    for (const r of robots) add(r.name, r.ate);
    if (acc.children.length === 0) acc.innerHTML = '<li>no ground truth</li>';
  }

  function renderStatus() {
    const s = document.getElementById('status');
    s.dataset.points = String(state.pointsShown);
    s.dataset.pointsTotal = String(state.pointsTotal);
    const live = state.report.mode === 'live' && !state.report.final;
    s.dataset.live = live ? '1' : '0';
    const v = state.report.version !== undefined
        ? (live ? ' · live, version ' : ' · version ') + state.report.version : '';
    s.textContent = state.pointsShown.toLocaleString('en') + ' points shown of ' +
        state.pointsTotal.toLocaleString('en') + v;
  }

  // ---- loading and polling ----
  const loaders = {
    report: async () => { state.report = await once('report', () => getJson('api/report')); },
    map: loadMap,
    trajectories: loadTrajectories,
    links: loadLinks,
  };

  async function refresh(first, known) {
    const v = known || await once('version', () => getJson('api/version'));
    const changed = Object.keys(loaders).filter((k) => first || v.parts[k] !== state.parts[k]);
    if (changed.length === 0) {
      state.version = v.version;
      return;
    }
    const has = (k) => changed.includes(k);
    // Everything is fetched at once; the links need the trajectories' robot ids.
    const [scene] = await Promise.all([
      has('map') || has('trajectories') ? once('scene', () => getJson('api/scene')) : null,
      has('report') ? loaders.report() : null,
      has('map') ? loadMap() : null,
      (async () => {
        if (has('trajectories')) await loadTrajectories();
        if (has('links') || has('trajectories')) await loadLinks();
      })(),
    ]);
    if (scene) applyScene(scene);
    if (changed.includes('report') || changed.includes('trajectories')) renderReport();
    // Only now: a refresh that failed half-way is tried again at the next answer.
    state.parts = v.parts;
    state.version = v.version;
    document.body.dataset.version = v.version;
    document.body.dataset.refreshes = String(++state.refreshes);
    renderStatus();
    applyVisibility();
  }

  async function markFirstFrame() {
    await contextRestored();  // a context lost during the load: the first frame is after it
    // The frame is complete once the GPU has drawn it: finish, then the next animation frame.
    // render(): three.js compiles the shaders, uploads the buffers and queues the draws (this
    // page's side); finish(): the GPU process draws them (SwiftShader: the CPU rasterises).
    mark('loaded');
    holdFrames = false;
    renderer.compile(scene, camera);
    mark('shaders_compiled');
    renderer.render(scene, camera);
    mark('render_submitted');
    renderer.getContext().finish();
    mark('rendered');
    requestAnimationFrame(() => {
      mark('first_frame');
      document.body.dataset.firstFrameMs = performance.now().toFixed(1);
      document.body.dataset.ready = '1';
    });
  }

  async function start() {
    resize();
    makeControls();
    document.getElementById('preset-top').onclick = () => preset('top');
    document.getElementById('preset-perspective').onclick = () => preset('perspective');
    document.getElementById('show-map').onchange = applyVisibility;
    document.getElementById('show-links').onchange = applyVisibility;
    document.getElementById('colour-by-robot').onchange = applyMapColours;
    document.getElementById('save-png').onclick = () => {
      renderer.render(scene, camera);
      const a = document.createElement('a');
      a.href = renderer.domElement.toDataURL('image/png');
      a.download = 'mapfuse-view.png';
      a.click();
    };
    try {
      await refresh(true);
      await markFirstFrame();
    } catch (e) {
      holdFrames = false;
      document.getElementById('status').textContent = 'error: ' + e.message;
      document.body.dataset.error = e.message;
    }
    // Then follow the folder: ask for the next version (the server holds the request until one
    // is published, up to 20 s) and reload what changed; a second between tries after an error.
    for (;;) {
      try {
        const v = await getJson('api/version?after=' + encodeURIComponent(state.version) +
                                '&wait_s=20');
        if (v.version !== state.version) await refresh(false, v);
        else await new Promise((ok) => setTimeout(ok, 200));
      } catch (e) {
        document.getElementById('status').textContent = 'error: ' + e.message;
        await new Promise((ok) => setTimeout(ok, 1000));
      }
    }
  }

  start();
  return {state, preset, gl: () => renderer.getContext()};
})();
