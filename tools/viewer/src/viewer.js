// The nmd view page's script (bundled by esbuild into one IIFE the page
// inlines; docs/viewer.md). Reads the clips' BVH text from the page, loads each
// with three.js's own BVHLoader, and plays them side by side in step: one
// panel (renderer, camera, OrbitControls) per clip, one shared clock.
// Foot contacts are computed here from the loaded skeleton (see contacts()).
// Dimensions: F frames of a clip, J bones (joints and End Sites).
import * as THREE from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

// Contact thresholds, in centimetres (a clip whose skeleton is under 10 units
// tall is taken to be in metres and the thresholds scaled by 0.01).
const kContactHeight = 2.5; // above the clip's floor (its lowest foot height)
const kContactSpeed = 15; // per second
const kFootPattern = /foot|toe/i;
const kRoleColours = { content: 0x3b82f6, style: 0xf97316, result: 0x22c55e };
const kOtherColours = [0x3b82f6, 0xf97316, 0x22c55e, 0xa855f7, 0xeab308, 0x06b6d4];
const kContactColour = 0xe11d48; // low and slow
const kSlideColour = 0xfacc15; // low but faster than kContactSpeed

// Reverses the page's escape of the text/plain blocks ('&' -> &amp;, '<' -> &lt;).
function unescapeBlock(s) {
  return s.replace(/&lt;|&amp;/g, (m) => (m === '&lt;' ? '<' : '&'));
}

// One clip: the bones from BVHLoader, their keyframes per frame, and the world
// positions of every bone at every frame (for contacts and the camera).
class ClipView {
  constructor(meta, index) {
    this.meta = meta;
    const text = unescapeBlock(document.getElementById(meta.id).textContent);
    const { skeleton, clip } = new BVHLoader().parse(text);
    this.bones = skeleton.bones; // J, depth-first, End Sites named ENDSITE
    this.root = this.bones[0];
    this.joints = this.bones.filter((b) => b.name !== 'ENDSITE').length;
    this.tracks = clip.tracks.map((t) => {
      const dot = t.name.lastIndexOf('.');
      const bone = this.root.getObjectByName(t.name.slice(0, dot));
      return { bone, property: t.name.slice(dot + 1), values: t.values };
    });
    // BVHLoader adds the OFFSET to a joint's position channels; the project's
    // parser (and so nmd) reads position channels as the local translation, in
    // place of the OFFSET. The page says, per joint in file order (the bones that
    // are not End Sites, depth first, the loader's order too), which components
    // have a channel; those get the OFFSET taken back out.
    const joints = this.bones.filter((b) => b.name !== 'ENDSITE');
    (meta.position_channels || []).forEach((mask, k) => {
      if (!mask || k >= joints.length) return;
      const bone = joints[k];
      const track = this.tracks.find((t) => t.bone === bone && t.property === 'position');
      if (!track) return;
      const offset = bone.position.toArray(); // the loader's rest position = OFFSET
      for (let f = 0; f < track.values.length; f += 3)
        for (let a = 0; a < 3; ++a) if (mask.includes('xyz'[a])) track.values[f + a] -= offset[a];
    });
    const times = clip.tracks[0].times;
    this.frames = times.length; // F
    this.frameTime = this.frames > 1 ? times[1] - times[0] : meta.frame_time;
    this.colour = kRoleColours[meta.role] ?? kOtherColours[index % kOtherColours.length];

    // World positions, F x J x 3.
    const J = this.bones.length;
    this.world = new Float32Array(this.frames * J * 3);
    const v = new THREE.Vector3();
    for (let f = 0; f < this.frames; ++f) {
      this.pose(f);
      this.root.updateMatrixWorld(true);
      for (let j = 0; j < J; ++j) {
        this.bones[j].getWorldPosition(v);
        v.toArray(this.world, (f * J + j) * 3);
      }
    }
    this.pose(0);
    this.contacts();
    // The joint the camera follows: the first, in file order, that travels at
    // least half as far (horizontally) as the joint that travels farthest. That
    // is the root in most files; in Bandai-Namco's, joint_Root stays at the
    // origin and the Hips carry the trajectory.
    const range = (j) => {
      let x0 = Infinity, x1 = -Infinity, z0 = Infinity, z1 = -Infinity;
      for (let f = 0; f < this.frames; ++f) {
        const p = this.at(f, j);
        x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]); z0 = Math.min(z0, p[2]); z1 = Math.max(z1, p[2]);
      }
      return Math.hypot(x1 - x0, z1 - z0);
    };
    const ranges = this.bones.map((b, j) => range(j));
    const most = Math.max(...ranges);
    this.follow = Math.max(0, ranges.findIndex((r) => r >= 0.5 * most));
  }

  // Sets every bone to frame f's keyframe (exact: no interpolation).
  pose(f) {
    for (const t of this.tracks) {
      if (t.property === 'position') t.bone.position.fromArray(t.values, f * 3);
      else if (t.property === 'quaternion') t.bone.quaternion.fromArray(t.values, f * 4);
    }
  }

  at(f, j) {
    const k = (f * this.bones.length + j) * 3;
    return [this.world[k], this.world[k + 1], this.world[k + 2]];
  }

  // Foot contacts. A foot joint is a bone whose name contains Foot or Toe (any
  // case). Floor = the lowest height any foot joint reaches in the clip. Joint j
  // is in contact at frame f when its height is within kContactHeight of the
  // floor and its speed (central difference of its world position over the
  // neighbouring frames, one-sided at the ends) is below kContactSpeed.
  contacts() {
    const F = this.frames;
    const J = this.bones.length;
    let lo = Infinity, hi = -Infinity;
    for (let j = 0; j < J; ++j) {
      const y = this.at(0, j)[1];
      lo = Math.min(lo, y);
      hi = Math.max(hi, y);
    }
    this.height = hi - lo;
    this.unit = this.height < 10 ? 0.01 : 1; // metres or centimetres
    this.feet = [];
    for (let j = 0; j < J; ++j) if (kFootPattern.test(this.bones[j].name)) this.feet.push(j);
    const floorJoints = this.feet.length ? this.feet : [...Array(J).keys()];
    this.floor = Infinity;
    for (let f = 0; f < F; ++f)
      for (const j of floorJoints) this.floor = Math.min(this.floor, this.at(f, j)[1]);
    this.contact = this.feet.map(() => new Uint8Array(F)); // per foot joint, F: 1 contact, 2 sliding
    this.contactCount = 0;
    this.slideCount = 0;
    const h = kContactHeight * this.unit;
    const s = kContactSpeed * this.unit;
    this.feet.forEach((j, k) => {
      for (let f = 0; f < F; ++f) {
        const a = this.at(Math.max(f - 1, 0), j);
        const b = this.at(Math.min(f + 1, F - 1), j);
        const dt = (Math.min(f + 1, F - 1) - Math.max(f - 1, 0)) * this.frameTime;
        const speed = dt > 0 ? Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]) / dt : 0;
        const low = this.at(f, j)[1] - this.floor < h;
        // Low and slow: a contact. Low but moving: the foot slides (or skims).
        this.contact[k][f] = low ? (speed < s ? 1 : 2) : 0;
        this.contactCount += low && speed < s ? 1 : 0;
        this.slideCount += low && speed >= s ? 1 : 0;
      }
    });
  }
}

// One panel: a renderer, a scene with the clip's stick figure, its contact
// marks and a ground grid, a camera that follows the root.
class Panel {
  constructor(clipView, container) {
    this.clip = clipView;
    const c = clipView;
    this.element = document.createElement('div');
    this.element.className = 'nmd-panel';
    container.appendChild(this.element);
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.element.appendChild(this.renderer.domElement);

    const label = document.createElement('div');
    label.className = 'nmd-label';
    const lines = [`<b></b>`];
    label.innerHTML = lines.join('');
    label.querySelector('b').textContent = c.meta.title;
    const add = (text) => {
      label.appendChild(document.createElement('br'));
      label.appendChild(document.createTextNode(text));
    };
    if (c.meta.role) add(`role: ${c.meta.role}`);
    if (c.meta.labels) add(`content: ${c.meta.labels.content}  style: ${c.meta.labels.style}`);
    add(`${c.joints} joints, ${c.frames} frames at ${(1 / c.frameTime).toFixed(3)} fps`);
    add(`${c.feet.length} foot joints: ${c.contactCount} contact frames (red), ${c.slideCount} sliding (yellow)`);
    label.style.color = '#' + new THREE.Color(c.colour).getHexString();
    this.element.appendChild(label);
    this.frameLabel = document.createElement('div');
    this.frameLabel.className = 'nmd-frame';
    this.element.appendChild(this.frameLabel);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1e1e24);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.2);
    sun.position.set(1, 2, 1.5);
    this.scene.add(sun);
    this.scene.add(c.root);

    // Ground grid around the root's path, on the floor.
    const unit = c.unit;
    let minX = Infinity, maxX = -Infinity, minZ = Infinity, maxZ = -Infinity;
    for (let f = 0; f < c.frames; ++f) {
      const p = c.at(f, c.follow);
      minX = Math.min(minX, p[0]); maxX = Math.max(maxX, p[0]);
      minZ = Math.min(minZ, p[2]); maxZ = Math.max(maxZ, p[2]);
    }
    const cell = 50 * unit;
    const size = Math.ceil((Math.max(maxX - minX, maxZ - minZ) + 600 * unit) / (2 * cell)) * 2 * cell;
    const grid = new THREE.GridHelper(size, Math.round(size / cell), 0x6b6b78, 0x3a3a44);
    grid.position.set(Math.round((minX + maxX) / 2 / cell) * cell, c.floor, Math.round((minZ + maxZ) / 2 / cell) * cell);
    this.scene.add(grid);

    // Contact marks: one flat disc per (foot joint, frame) in contact, so a
    // planted foot leaves a dot and a sliding one a streak.
    // Frames where a foot joint is near the floor but moving get a yellow mark.
    const disc = new THREE.CircleGeometry(2.2 * unit, 12).rotateX(-Math.PI / 2);
    const m = new THREE.Matrix4();
    this.marks = new THREE.Group();
    for (const [kind, colour] of [[2, kSlideColour], [1, kContactColour]]) {
      const at = [];
      c.feet.forEach((j, k) => {
        for (let f = 0; f < c.frames; ++f) if (c.contact[k][f] === kind) at.push(c.at(f, j));
      });
      const mesh = new THREE.InstancedMesh(disc, new THREE.MeshBasicMaterial({ color: colour }), Math.max(at.length, 1));
      mesh.count = at.length;
      at.forEach((p, i) => mesh.setMatrixAt(i, m.makeTranslation(p[0], c.floor + (0.5 - 0.1 * kind) * unit, p[2])));
      this.marks.add(mesh);
    }
    this.scene.add(this.marks);

    // The stick figure: a cylinder per bone (parent to child), a sphere per joint.
    const material = new THREE.MeshLambertMaterial({ color: c.colour });
    this.contactMaterial = new THREE.MeshLambertMaterial({ color: kContactColour });
    this.boneMaterial = material;
    const r = Math.max(c.height, 1) * 0.012;
    const cyl = new THREE.CylinderGeometry(r, r, 1, 8).translate(0, 0.5, 0).rotateX(Math.PI / 2);
    const ball = new THREE.SphereGeometry(r * 1.6, 10, 8);
    this.sticks = [];
    this.balls = [];
    // A root that does not travel (Bandai-Namco's joint_Root, at the origin) is
    // a reference point, not a body part: neither it nor its sticks are drawn.
    const hidden = c.follow !== 0 ? 0 : -1;
    c.bones.forEach((b, j) => {
      if (j === hidden) return;
      const parent = c.bones.indexOf(b.parent);
      if (parent >= 0 && parent !== hidden) {
        const mesh = new THREE.Mesh(cyl, material);
        this.scene.add(mesh);
        this.sticks.push({ mesh, j, parent });
      }
      if (b.name !== 'ENDSITE') {
        const mesh = new THREE.Mesh(ball, material);
        this.scene.add(mesh);
        this.balls.push({ mesh, j, foot: c.feet.indexOf(j) });
      }
    });

    this.camera = new THREE.PerspectiveCamera(35, 1, unit, 100000 * unit);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = false;
    this.resetCamera();
  }

  resetCamera() {
    const c = this.clip;
    const p = c.at(this.frame ?? 0, c.follow);
    const target = new THREE.Vector3(p[0], c.floor + c.height * 0.5, p[2]);
    const offset = new THREE.Vector3(0.55, 0.3, 1).normalize().multiplyScalar(c.height * 2.7);
    this.controls.target.copy(target);
    this.camera.position.copy(target).add(offset);
    this.controls.update();
  }

  // Shows frame f: pose, sticks, balls (foot joints in contact turn red), and
  // moves the camera with the root (the orbit offset is kept).
  show(f) {
    const c = this.clip;
    const prev = this.frame ?? f;
    this.frame = f;
    const a = new THREE.Vector3(), b = new THREE.Vector3();
    for (const s of this.sticks) {
      a.fromArray(c.at(f, s.parent));
      b.fromArray(c.at(f, s.j));
      s.mesh.position.copy(a);
      s.mesh.scale.set(1, 1, Math.max(a.distanceTo(b), 1e-6));
      s.mesh.lookAt(b);
    }
    for (const ball of this.balls) {
      ball.mesh.position.fromArray(c.at(f, ball.j));
      ball.mesh.material = ball.foot >= 0 && c.contact[ball.foot][f] === 1 ? this.contactMaterial : this.boneMaterial;
    }
    const p0 = c.at(prev, c.follow), p1 = c.at(f, c.follow);
    const d = new THREE.Vector3(p1[0] - p0[0], 0, p1[2] - p0[2]);
    this.camera.position.add(d);
    this.controls.target.add(d);
    this.controls.update();
    this.frameLabel.textContent = `frame ${f + 1} / ${c.frames}`;
  }

  render() {
    const w = this.element.clientWidth, h = this.element.clientHeight;
    const canvas = this.renderer.domElement;
    if (canvas.width !== Math.floor(w * this.renderer.getPixelRatio()) || canvas.height !== Math.floor(h * this.renderer.getPixelRatio())) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / Math.max(h, 1);
      this.camera.updateProjectionMatrix();
    }
    this.renderer.render(this.scene, this.camera);
  }
}

// The player: one clock for every panel. The timeline is as long as the
// longest clip, in steps of the smallest frame time; a shorter clip holds its
// last frame.
class Player {
  constructor(data) {
    this.clips = data.clips.map((meta, i) => new ClipView(meta, i));
    const container = document.getElementById('nmd-panels');
    this.panels = this.clips.map((c) => new Panel(c, container));
    this.step = Math.min(...this.clips.map((c) => c.frameTime));
    this.duration = Math.max(...this.clips.map((c) => (c.frames - 1) * c.frameTime));
    this.steps = Math.round(this.duration / this.step) + 1;
    this.time = 0;
    this.playing = false;
    this.speed = 1;
    this.loop = true;

    this.slider = document.getElementById('nmd-slider');
    this.slider.max = String(this.steps - 1);
    this.slider.addEventListener('input', () => this.seek(Number(this.slider.value)));
    this.playButton = document.getElementById('nmd-play');
    this.playButton.addEventListener('click', () => this.setPlaying(!this.playing));
    document.getElementById('nmd-speed').addEventListener('change', (e) => (this.speed = Number(e.target.value)));
    document.getElementById('nmd-loop').addEventListener('change', (e) => (this.loop = e.target.checked));
    document.getElementById('nmd-contacts').addEventListener('change', (e) => {
      for (const p of this.panels) p.marks.visible = e.target.checked;
    });
    document.getElementById('nmd-reset').addEventListener('click', () => this.panels.forEach((p) => p.resetCamera()));
    document.addEventListener('keydown', (e) => {
      if (e.target instanceof HTMLInputElement && e.target.type !== 'range') return;
      if (e.code === 'Space') { e.preventDefault(); this.setPlaying(!this.playing); }
    });
    // Orbiting one panel orbits all of them the same way (comparable views).
    let syncing = false;
    for (const p of this.panels) {
      p.controls.addEventListener('change', () => {
        if (syncing) return;
        syncing = true;
        const offset = p.camera.position.clone().sub(p.controls.target);
        for (const q of this.panels) {
          if (q === p) continue;
          q.camera.position.copy(q.controls.target).add(offset);
          q.controls.update();
        }
        syncing = false;
      });
    }
    this.last = null;
    this.showTime();
    const tick = (now) => {
      // At most 0.1 s per tick, so a stalled tab does not jump ahead.
      if (this.playing && this.last !== null) this.advance(Math.min((now - this.last) / 1000, 0.1) * this.speed);
      this.last = now;
      this.render();
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  setPlaying(on) {
    if (on && !this.loop && this.time >= this.duration) this.time = 0;
    this.playing = on;
    this.playButton.textContent = on ? 'Pause' : 'Play';
  }

  advance(dt) {
    this.time += dt;
    if (this.time > this.duration) {
      if (this.loop && this.duration > 0) this.time %= this.duration;
      else { this.time = this.duration; this.setPlaying(false); }
    }
    this.showTime();
  }

  seek(step) {
    this.time = Math.min(Math.max(step, 0), this.steps - 1) * this.step;
    this.showTime();
  }

  frameOf(c) { return Math.min(Math.round(this.time / c.frameTime), c.frames - 1); }

  showTime() {
    this.panels.forEach((p) => p.show(this.frameOf(p.clip)));
    this.slider.value = String(Math.round(this.time / this.step));
    document.getElementById('nmd-time').textContent = `${this.time.toFixed(2)} s / ${this.duration.toFixed(2)} s`;
  }

  render() { for (const p of this.panels) p.render(); }
}

// #selftest[&seek=0.4]: plays for a while, seeks with the slider (to that
// fraction of the timeline), and writes what it saw
// as JSON into #nmd-selftest (read by tests/nmd/view/browser_test.py through
// chromium --dump-dom). #frame=N shows slider step N, paused.
function selftest(player, fraction) {
  const report = {
    clips: player.clips.map((c) => ({
      name: c.meta.name, joints: c.joints, frames: c.frames, frame_time: c.frameTime,
      parsed_joints: c.meta.joints, parsed_frames: c.meta.frames,
      foot_joints: c.feet.map((j) => c.bones[j].name), contacts: c.contactCount, sliding: c.slideCount,
      floor: c.floor, height: c.height, follow: c.bones[c.follow].name,
    })),
  };
  const out = document.getElementById('nmd-selftest');
  const finish = () => {
    report.panels = player.panels.map((p) => {
      // The canvas below the clip's label (the label is drawn in the same colour).
      const r = p.renderer.domElement.getBoundingClientRect();
      const top = p.element.querySelector('.nmd-label').getBoundingClientRect().bottom;
      return { x: r.left, y: top, width: r.width, height: r.bottom - top, colour: '#' + new THREE.Color(p.clip.colour).getHexString() };
    });
    report.device_pixel_ratio = window.devicePixelRatio || 1;
    out.textContent = JSON.stringify(report); // stays hidden: read from the DOM
    document.title = 'selftest done';
  };
  const start = player.panels.map((p) => p.frame);
  player.setPlaying(true);
  let ticks = 0;
  const wait = () => {
    // Plays until every clip has moved on by a few frames, or 300 ticks.
    const moved = player.panels.every((p, i) => p.frame >= start[i] + 3);
    if (!moved && ++ticks < 300) { requestAnimationFrame(wait); return; }
    player.setPlaying(false);
    report.play = { start, after: player.panels.map((p) => p.frame), ticks };
    // Seek with the slider as a user would: set its value, fire 'input'.
    const step = Math.floor((player.steps - 1) * fraction);
    player.slider.value = String(step);
    player.slider.dispatchEvent(new Event('input'));
    const expected = player.clips.map((c) => Math.min(Math.round((step * player.step) / c.frameTime), c.frames - 1));
    report.seek = {
      step,
      frames: player.panels.map((p) => p.frame),
      expected,
      // The drawn ball of the followed joint is where the loader's skeleton puts it then.
      follow_error: player.panels.map((p, i) => {
        const ball = p.balls.find((b) => b.j === p.clip.follow).mesh.position;
        const q = p.clip.at(expected[i], p.clip.follow);
        return Math.hypot(ball.x - q[0], ball.y - q[1], ball.z - q[2]);
      }),
      follow_moved: player.panels.map((p, i) => {
        const a = p.clip.at(0, p.clip.follow), b = p.clip.at(expected[i], p.clip.follow);
        return Math.hypot(a[0] - b[0], a[2] - b[2]);
      }),
    };
    player.render();
    requestAnimationFrame(() => requestAnimationFrame(finish));
  };
  requestAnimationFrame(wait);
}

function main() {
  try {
    const data = JSON.parse(document.getElementById('nmd-data').textContent);
    const player = new Player(data);
    window.nmdPlayer = player;
    const hash = new URLSearchParams(location.hash.slice(1));
    if (hash.has('frame')) player.seek(Number(hash.get('frame')));
    if (hash.has('selftest')) selftest(player, hash.has('seek') ? Number(hash.get('seek')) : 0.4);
    else if (!hash.has('frame')) player.setPlaying(true);
  } catch (e) {
    const el = document.getElementById('nmd-error');
    el.textContent = `nmd view: ${e && e.stack ? e.stack : e}`;
    el.hidden = false;
    const out = document.getElementById('nmd-selftest');
    out.textContent = JSON.stringify({ error: String(e && e.message ? e.message : e) });
  }
}

main();
