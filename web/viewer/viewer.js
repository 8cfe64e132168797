// visgrasp's viewer of one run (docs/viewer.md): draws window.visgraspScene (scene.js, written by
// `visgrasp view`) with three.js (three.min.js, the global THREE). A classic script, so that the
// page opens from file://. When drawn it sets window.visgraspViewer.ready; the object also lets
// a test or a user's script turn layers on and off, pick a surface or a hand frame, and project
// points to the canvas.
(function () {
  'use strict';
  const api = { ready: false, error: '' };
  window.visgraspViewer = api;
  const statusEl = document.getElementById('status');
  function fail(message) {
    api.error = message;
    statusEl.textContent = message;
  }
  if (!window.THREE) return fail('three.min.js did not load: it must sit beside index.html');
  const S = window.visgraspScene;
  if (!S || S.format !== 'visgrasp.viewer/1') {
    return fail('scene.js did not load, or is not a visgrasp.viewer/1 scene');
  }
  const canvas = document.getElementById('view');
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    return fail('WebGL is not available in this browser: ' + e.message);
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);

  // Colours, as in the static figures (docs/results.md).
  const COLOURS = {
    object: 0xb4b4b4, reconstruction: 0x4f8cf2, traces: 0xe6c300, approach: 0x00aadc,
    contacts: 0xff0000, cones: 0xff6060, true_contacts: 0xff8200, plane: 0xc800c8,
    com: 0x14a028, cameras: 0x555555, hand: 0xd9a673, table: 0xcfcfcf,
  };
  const V = (a, i) => new THREE.Vector3(a[3 * i], a[3 * i + 1], a[3 * i + 2]);
  const target = new THREE.Vector3().fromArray(S.view.target);
  const radius = S.view.radius;

  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f4f4);
  const camera = new THREE.PerspectiveCamera(40, 1, radius * 0.01, radius * 200);
  camera.up.set(0, 0, 1);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a8a, 1.3));
  const key = new THREE.DirectionalLight(0xffffff, 1.7);
  key.position.set(0.4, 0.6, 1);
  camera.add(key);
  key.target.position.copy(target);
  scene.add(key.target);
  scene.add(camera);

  let dirty = true;  // render at the next animation frame
  const layers = {};
  function layer(name, label, visible) {
    const group = new THREE.Group();
    group.name = name;
    group.visible = visible !== false;
    scene.add(group);
    layers[name] = { group: group, label: label, colour: COLOURS[name] };
    return group;
  }
  function geometry(positions, indices) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    if (indices) g.setIndex(indices);
    g.computeVertexNormals();
    return g;
  }
  function line(flat, colour, loop) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(flat, 3));
    const m = new THREE.LineBasicMaterial({ color: colour });
    return loop ? new THREE.LineLoop(g, m) : new THREE.Line(g, m);
  }
  function ball(p, r, colour) {
    const m = new THREE.Mesh(new THREE.SphereGeometry(r, 20, 14),
      new THREE.MeshBasicMaterial({ color: colour }));
    m.position.copy(p);
    return m;
  }

  // The true object and the reconstruction's surfaces.
  if (S.object) {
    layer('object', 'true object').add(new THREE.Mesh(geometry(S.object.positions, S.object.indices),
      new THREE.MeshLambertMaterial({ color: COLOURS.object })));
  }
  const surfaces = S.reconstruction || [];
  const surfaceGroup = layer('reconstruction', 'reconstruction');
  const surfaceMaterial = new THREE.MeshLambertMaterial({
    color: COLOURS.reconstruction, transparent: !!S.object, opacity: S.object ? 0.55 : 1,
    depthWrite: !S.object, side: THREE.DoubleSide });
  const surfaceMeshes = [];
  let surfaceIndex = -1;
  function setSurface(i) {
    if (!surfaces.length) return;
    i = Math.max(0, Math.min(surfaces.length - 1, i | 0));
    if (!surfaceMeshes[i]) {
      let indices = null;
      for (let k = i; k >= 0 && !indices; --k) indices = surfaces[k].indices || null;
      surfaceMeshes[i] = new THREE.Mesh(geometry(surfaces[i].positions, indices), surfaceMaterial);
    }
    if (surfaceIndex >= 0) surfaceGroup.remove(surfaceMeshes[surfaceIndex]);
    surfaceGroup.add(surfaceMeshes[i]);
    surfaceIndex = i;
    const s = surfaces[i];
    document.getElementById('surface-label').textContent =
      (s.final ? 'final, step ' : 'step ') + s.step + ' (' + (i + 1) + ' of ' + surfaces.length + ')';
    document.getElementById('surface').value = i;
    dirty = true;
  }

  // The grasp: traces, approach paths, contacts with normals and friction cones, plane, centre of mass.
  const G = S.grasp;
  let scale = 0;  // the grasp polygon's size: the longest distance between two contacts
  const contacts = [];
  if (G) {
    const n = G.contacts.length / 3;
    for (let i = 0; i < n; ++i) contacts.push(V(G.contacts, i));
    for (let i = 1; i < n; ++i)
      for (let j = 0; j < i; ++j) scale = Math.max(scale, contacts[i].distanceTo(contacts[j]));
    if (!(scale > 0)) scale = 0.05;
    const rc = Math.min(0.005, Math.max(0.0015, 0.05 * scale));
    const traces = layer('traces', 'floating grasp points');
    for (const t of G.traces) if (t.length >= 6) traces.add(line(t, COLOURS.traces));
    const approach = layer('approach', 'approach paths');
    for (const a of G.approach) if (a.length >= 6) approach.add(line(a, COLOURS.approach));
    const cs = layer('contacts', 'contacts and normals');
    const cones = layer('cones', 'friction cones (mu ' + G.mu + ')');
    const coneMaterial = new THREE.MeshBasicMaterial({ color: COLOURS.cones, transparent: true,
      opacity: 0.35, side: THREE.DoubleSide, depthWrite: false });
    const length = 0.3 * scale;
    for (let i = 0; i < n; ++i) {
      const p = contacts[i], nn = V(G.normals, i);
      cs.add(ball(p, rc, COLOURS.contacts));
      cs.add(line([p.x, p.y, p.z, p.x + length * nn.x, p.y + length * nn.y, p.z + length * nn.z],
        COLOURS.contacts));
      const cone = new THREE.Mesh(new THREE.ConeGeometry(length * G.mu, length, 24, 1, true), coneMaterial);
      cone.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), nn.clone().negate());
      cone.position.copy(p).addScaledVector(nn, 0.5 * length);
      cones.add(cone);
    }
    const plane = layer('plane', 'grasp plane and polygon');
    if (n >= 3) plane.add(line(G.contacts, COLOURS.plane, true));
    if (G.plane_normal) {
      const centre = new THREE.Vector3();
      for (const p of contacts) centre.add(p);
      centre.multiplyScalar(1 / Math.max(1, n));
      const disc = new THREE.Mesh(new THREE.CircleGeometry(0.8 * scale, 48),
        new THREE.MeshBasicMaterial({ color: COLOURS.plane, transparent: true, opacity: 0.15,
          side: THREE.DoubleSide, depthWrite: false }));
      disc.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), new THREE.Vector3().fromArray(G.plane_normal));
      disc.position.copy(centre);
      plane.add(disc);
    }
    if (G.true_contacts.length) {
      const tc = layer('true_contacts', 'contacts on the true object');
      for (const c of G.true_contacts)
        tc.add(ball(new THREE.Vector3().fromArray(c.position), 0.6 * rc, COLOURS.true_contacts));
    }
  }
  if (!(scale > 0)) scale = 0.05;
  if (S.centre_of_mass) {
    const rc = Math.min(0.006, Math.max(0.002, 0.06 * scale));
    layer('com', 'centre of mass').add(ball(new THREE.Vector3().fromArray(S.centre_of_mass), rc, COLOURS.com));
  }

  // The cameras as frusta, and the table.
  if (S.cameras.length) {
    const cams = layer('cameras', 'cameras (' + S.cameras.length + ')');
    for (const c of S.cameras) {
      const o = c.centre, k = c.corners, flat = [];
      for (let i = 0; i < 4; ++i) flat.push(o[0], o[1], o[2], k[3 * i], k[3 * i + 1], k[3 * i + 2]);
      for (let i = 0; i < 4; ++i) {
        const j = (i + 1) % 4;
        flat.push(k[3 * i], k[3 * i + 1], k[3 * i + 2], k[3 * j], k[3 * j + 1], k[3 * j + 2]);
      }
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(flat, 3));
      cams.add(new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: COLOURS.cameras })));
    }
  }
  if (S.support_plane) {
    const p = S.support_plane, n = new THREE.Vector3(p[0], p[1], p[2]);
    const len = n.length();
    if (len > 0) {
      n.multiplyScalar(1 / len);
      const grid = new THREE.GridHelper(6 * radius, 24, COLOURS.table, COLOURS.table);
      grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), n);
      grid.position.copy(target).addScaledVector(n, -(n.dot(target) + p[3] / len));
      layer('table', 'table').add(grid);
    }
  }

  // The hand: one mesh per piece, placed by each frame's 3 x 4 matrices.
  const H = S.hand;
  const pieces = [];
  let frameIndex = -1;
  if (H) {
    const hand = layer('hand', 'hand (' + H.name + ')');
    const material = new THREE.MeshLambertMaterial({ color: COLOURS.hand });
    for (const p of H.pieces) {
      const m = new THREE.Mesh(geometry(p.positions, p.indices), material);
      m.matrixAutoUpdate = false;
      m.userData.centroid = new THREE.Vector3();
      for (let i = 0; i < p.positions.length / 3; ++i) m.userData.centroid.add(V(p.positions, i));
      m.userData.centroid.multiplyScalar(3 / Math.max(3, p.positions.length));
      hand.add(m);
      pieces.push(m);
    }
  }
  function frameLabel(i) {
    const t = H.frames[i].t;
    let phase = 'at the grasp';
    if (H.frames.length > 1) {
      phase = t < H.approach_start_s ? 'to the approach start'
        : (t < H.guarded_close_start_s ? 'approach' : 'guarded close');
    }
    return 't ' + t.toFixed(2) + ' s, ' + phase + ' (' + (i + 1) + ' of ' + H.frames.length + ')';
  }
  function setFrame(i) {
    if (!H || !H.frames.length) return;
    i = Math.max(0, Math.min(H.frames.length - 1, i | 0));
    const m = H.frames[i].m;
    for (let k = 0; k < pieces.length; ++k) {
      const a = 12 * k;
      pieces[k].matrix.set(m[a], m[a + 1], m[a + 2], m[a + 3], m[a + 4], m[a + 5], m[a + 6], m[a + 7],
        m[a + 8], m[a + 9], m[a + 10], m[a + 11], 0, 0, 0, 1);
      pieces[k].matrixWorldNeedsUpdate = true;
    }
    frameIndex = i;
    document.getElementById('time').value = i;
    document.getElementById('time-label').textContent = frameLabel(i);
    dirty = true;
  }

  // The layer list.
  const list = document.getElementById('layers');
  for (const name of Object.keys(layers)) {
    const l = layers[name];
    const label = document.createElement('label');
    const box = document.createElement('input');
    box.type = 'checkbox';
    box.checked = l.group.visible;
    box.dataset.layer = name;
    box.addEventListener('change', () => { l.group.visible = box.checked; dirty = true; });
    const swatch = document.createElement('span');
    swatch.className = 'swatch';
    swatch.style.background = '#' + l.colour.toString(16).padStart(6, '0');
    label.append(box, swatch, document.createTextNode(l.label));
    list.appendChild(label);
  }
  function setLayer(name, visible) {
    if (!layers[name]) return false;
    layers[name].group.visible = !!visible;
    const box = list.querySelector('input[data-layer="' + name + '"]');
    if (box) box.checked = !!visible;
    dirty = true;
    return true;
  }

  // The title and what the run says.
  document.getElementById('title').textContent = 'visgrasp: ' + S.title;
  document.title = 'visgrasp: ' + S.title;
  const lines = ['status: ' + (S.status || 'unknown') + ' (stage ' + S.stage + ')'];
  if (G) {
    lines.push('grasp: ' + contacts.length + ' contacts, planner ' + G.status);
    if (G.true_force_closure !== undefined) {
      lines.push('true object: ' + (G.true_force_closure ? 'force closure' : 'NO force closure') +
        (G.true_epsilon !== undefined && G.true_epsilon !== null ? ', epsilon ' + Number(G.true_epsilon).toPrecision(3) : ''));
    }
  }
  if (H) lines.push('hand: ' + H.name + ', ' + H.pieces.length + ' pieces, ' + H.frames.length + ' frames');
  if (S.cameras_note) lines.push(S.cameras_note);
  statusEl.textContent = lines.join('\n');

  // Sliders and play.
  const surfaceSlider = document.getElementById('surface');
  surfaceSlider.max = Math.max(0, surfaces.length - 1);
  surfaceSlider.addEventListener('input', () => setSurface(+surfaceSlider.value));
  if (!surfaces.length) document.getElementById('surface-row').style.display = 'none';
  const timeSlider = document.getElementById('time');
  const playButton = document.getElementById('play');
  let playing = false, clock = 0, last = 0;
  if (H && H.frames.length > 1) {
    timeSlider.max = H.frames.length - 1;
    timeSlider.addEventListener('input', () => { playing = false; playButton.textContent = 'play'; setFrame(+timeSlider.value); });
    playButton.addEventListener('click', () => {
      playing = !playing;
      if (playing && frameIndex >= H.frames.length - 1) setFrame(0);
      clock = H.frames[Math.max(0, frameIndex)].t;
      last = performance.now();
      playButton.textContent = playing ? 'pause' : 'play';
    });
  } else {
    playButton.style.display = 'none';
    timeSlider.style.display = 'none';
    if (!H) document.getElementById('time-row').style.display = 'none';
  }

  // Orbit, pan and zoom about the target.
  const home = new THREE.Vector3().fromArray(S.view.home || [1, -1.2, 0.7]).normalize();
  const orbit = { target: target.clone(), dist: 1, theta: 0, phi: 0 };
  function reset() {
    orbit.target.copy(target);
    orbit.theta = Math.atan2(home.y, home.x);
    orbit.phi = Math.asin(home.z);
    orbit.dist = 1.05 * radius / Math.sin(0.5 * THREE.MathUtils.degToRad(camera.fov));
    dirty = true;
  }
  function placeCamera() {
    const c = Math.cos(orbit.phi);
    camera.position.set(orbit.target.x + orbit.dist * c * Math.cos(orbit.theta),
      orbit.target.y + orbit.dist * c * Math.sin(orbit.theta), orbit.target.z + orbit.dist * Math.sin(orbit.phi));
    camera.lookAt(orbit.target);
    camera.updateMatrixWorld();
  }
  let drag = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (drag.pan) {
      const k = orbit.dist * 0.0015;
      const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
      const up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
      orbit.target.addScaledVector(right, -dx * k).addScaledVector(up, dy * k);
    } else {
      orbit.theta -= dx * 0.008;
      orbit.phi = Math.max(-1.5, Math.min(1.5, orbit.phi + dy * 0.008));
    }
    dirty = true;
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    orbit.dist *= Math.exp(0.001 * e.deltaY);
    dirty = true;
  }, { passive: false });
  canvas.addEventListener('dblclick', reset);

  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) ||
        canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
      renderer.setSize(w, h, false);
      camera.aspect = w / Math.max(1, h);
      // The scene's centre in the middle of what the panel leaves free.
      const panel = document.getElementById('panel').offsetWidth + 16;
      if (w > 2.5 * panel) camera.setViewOffset(w + panel, h, 0, 0, w, h);
      else camera.clearViewOffset();
      camera.updateProjectionMatrix();
      dirty = true;
    }
  }
  function render() {
    resize();
    placeCamera();
    renderer.render(scene, camera);
    dirty = false;
  }
  function tick(now) {
    if (playing && H) {
      clock += (now - last) / 1000;
      last = now;
      let i = frameIndex;
      while (i + 1 < H.frames.length && H.frames[i + 1].t <= clock) ++i;
      if (i !== frameIndex) setFrame(i);
      if (i >= H.frames.length - 1) { playing = false; playButton.textContent = 'play'; }
    }
    if (dirty) render();
    requestAnimationFrame(tick);
  }

  // Where a world point lands on the canvas (CSS pixels from its top left).
  function project(p) {
    placeCamera();
    const v = new THREE.Vector3(p[0], p[1], p[2]).project(camera);
    const r = canvas.getBoundingClientRect();
    return { x: r.left + (v.x + 1) / 2 * r.width, y: r.top + (1 - v.y) / 2 * r.height,
      inside: v.z > -1 && v.z < 1 && Math.abs(v.x) <= 1 && Math.abs(v.y) <= 1 };
  }
  // Points each layer is sure to cover on the canvas when it is drawn alone: the object's
  // vertices, the contacts' and the centre of mass's centres, the centroids of the hand's
  // (convex) pieces at the current frame.
  function points() {
    const out = { object: [], contacts: contacts.map((p) => p.toArray()), hand: [], com: S.centre_of_mass };
    if (S.object) {
      const a = S.object.positions, n = a.length / 3, step = Math.max(1, Math.floor(n / 60));
      for (let i = 0; i < n; i += step) out.object.push([a[3 * i], a[3 * i + 1], a[3 * i + 2]]);
    }
    for (const m of pieces) {
      m.updateMatrixWorld();
      out.hand.push(m.userData.centroid.clone().applyMatrix4(m.matrixWorld).toArray());
    }
    return out;
  }

  reset();
  setSurface(surfaces.length - 1);
  if (H) setFrame(0);
  render();
  Object.assign(api, {
    ready: true,
    layers: Object.keys(layers),
    surfaces: surfaces.length,
    frames: H ? H.frames.length : 0,
    colours: COLOURS,
    setLayer: setLayer,
    setSurface: setSurface,
    setFrame: setFrame,
    project: project,
    points: points,
    render: render,
    reset: reset,
  });
  requestAnimationFrame(tick);
})();
