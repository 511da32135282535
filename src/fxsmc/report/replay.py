"""``replay.html``: the arm moving along the run, drawn by three.js (vendored, inline).

One page holds the shapes once and, per arm drawn (a run, each law of a comparison, and the
reference as a translucent ghost), the pose of every shape at every frame and the tool path;
the page only sets poses and renders. Play/pause, a time slider, a speed choice, and one
checkbox per arm; the mouse orbits, pans and zooms (three.js OrbitControls).

``window.replay`` exposes ``frames``, ``show(k)`` and ``ready`` for the browser tests.
"""

from __future__ import annotations

import base64
import json
from importlib import resources

import numpy as np

from .arm import ArmGeometry
from .page import document

#: frames kept in the page: enough for a smooth replay, few enough to keep the page small
MAX_FRAMES = 240
#: colours of the laws, in the order of the comparison (Matplotlib's tab10, as in the figures)
COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")
GHOST = "#5f9ea0"


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def frame_indices(samples: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Evenly spaced sample indices, always including the first and the last."""
    if samples <= max_frames:
        return np.arange(samples)
    return np.unique(np.round(np.linspace(0, samples - 1, max_frames)).astype(int))


def _hold_finite(q: np.ndarray) -> np.ndarray:
    """``q`` with each row holding a NaN or inf replaced by the last finite row (a diverged run
    stops where it left the numbers; before any finite row, zeros)."""
    out = q.copy()
    last = np.zeros(q.shape[1])
    for k, row in enumerate(q):
        if np.all(np.isfinite(row)):
            last = row
        else:
            out[k] = last
    return out


def replay_data(geo: ArmGeometry, t: np.ndarray, runs: dict[str, np.ndarray], reference: np.ndarray,
                title: str) -> dict:
    """The page's data: ``runs`` maps a name to joint positions (samples, n) at times ``t``;
    ``reference`` is q_d at the same times."""
    keep = frame_indices(len(t))
    runs = {name: _hold_finite(np.asarray(q, dtype=float)[keep]) for name, q in runs.items()}
    reference = _hold_finite(np.asarray(reference, dtype=float)[keep])
    arms = []
    single = len(runs) == 1
    for k, (name, q) in enumerate(runs.items()):
        poses, path = geo.poses(q)
        arms.append(dict(name=name, color=None if single else COLORS[k % len(COLORS)], ghost=False,
                         poses=_b64(poses), path=_b64(path)))
    poses, path = geo.poses(reference)
    arms.append(dict(name="reference q_d", color=GHOST, ghost=True, poses=_b64(poses), path=_b64(path)))
    shapes = []
    for s in geo.shapes:
        if s.box is not None:
            shapes.append(dict(color=s.color, box=list(s.box)))
        else:
            shapes.append(dict(color=s.color, positions=_b64(s.positions.astype(np.float32)),
                               indices=_b64(s.indices.astype(np.uint32))))
    return dict(title=title, times=[float(x) for x in np.asarray(t)[keep]], shapes=shapes, arms=arms,
                planar=geo.planar, size=geo.size)


def _vendor(name: str) -> str:
    return resources.files("fxsmc.report").joinpath("vendor", name).read_text(encoding="utf-8")


def replay_page(data: dict) -> str:
    """The whole page: three.js, OrbitControls, the data and the player, all inline."""
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    body = [
        '<div id="bar"><button id="play">pause</button> <input id="slider" type="range" min="0" value="0" step="1"> '
        '<span id="time">t = 0 s</span> <label>speed <select id="speed"><option>0.25</option><option>0.5</option>'
        '<option selected>1</option><option>2</option></select></label></div>',
        '<div id="arms"></div>',
        '<canvas id="view" width="960" height="600"></canvas>',
        '<p class="muted">Drag to orbit, right-drag to pan, wheel to zoom. The line of each arm is its tool path; '
        'the translucent arm follows the reference q_d.</p>',
        f'<script type="application/json" id="replay-data">{payload}</script>',
        f"<script>{_vendor('three.min.js')}</script>",
        f"<script>{_vendor('OrbitControls.js')}</script>",
        f"<script>{PLAYER}</script>",
    ]
    style = ("<style>#view { width: 100%; max-width: 960px; height: auto; border: 1px solid var(--line); background: #fff; }"
             "#bar { margin: 8px 0; } #slider { width: 55%; vertical-align: middle; } #arms label { margin-right: 14px; }"
             ".swatch { display: inline-block; width: 12px; height: 12px; border-radius: 2px; margin-right: 4px; }</style>")
    return document(f"Replay: {data['title']}", body, head_extra=style)


PLAYER = r"""
(function () {
  const D = JSON.parse(document.getElementById('replay-data').textContent);
  const bytes = (b64) => { const s = atob(b64), u = new Uint8Array(s.length); for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i); return u.buffer; };
  const T = D.times.length, S = D.shapes.length;
  const canvas = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setClearColor(0xffffff, 1);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(40, canvas.width / canvas.height, 0.01 * D.size, 50 * D.size);
  if (D.planar) { camera.position.set(0, 0, 3.2 * D.size); }
  else { camera.up.set(0, 0, 1); camera.position.set(1.05 * D.size, -1.05 * D.size, 0.8 * D.size); }
  const target = D.planar ? new THREE.Vector3(0, 0, 0) : new THREE.Vector3(0, 0, 0.35 * D.size);
  camera.lookAt(target);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 0.9));
  const sun = new THREE.DirectionalLight(0xffffff, 0.6); sun.position.set(2, -3, 4); scene.add(sun);
  const grid = new THREE.GridHelper(2 * D.size, 10, 0xbbbbbb, 0xdddddd);
  grid.rotation.x = Math.PI / 2;  // into the x-y plane: the floor of a z-up robot, the plane of a planar arm
  if (D.planar) grid.position.z = -0.05 * D.size;
  scene.add(grid);
  const geometries = D.shapes.map((s) => {
    if (s.box) return new THREE.BoxGeometry(s.box[0], s.box[1], s.box[2]);
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(bytes(s.positions)), 3));
    g.setIndex(new THREE.BufferAttribute(new Uint32Array(bytes(s.indices)), 1));
    g.computeVertexNormals();
    return g;
  });
  const arms = D.arms.map((a) => {
    const group = new THREE.Group();
    const meshes = D.shapes.map((s, j) => {
      const color = a.color ? new THREE.Color(a.color) : new THREE.Color(s.color[0], s.color[1], s.color[2]);
      const m = new THREE.Mesh(geometries[j], new THREE.MeshStandardMaterial({ color: color, roughness: 0.6, metalness: 0.1, flatShading: true, side: THREE.DoubleSide,
        transparent: a.ghost, opacity: a.ghost ? 0.28 : 1.0, depthWrite: !a.ghost }));
      group.add(m); return m;
    });
    const path = new Float32Array(bytes(a.path));
    const lineGeo = new THREE.BufferGeometry(); lineGeo.setAttribute('position', new THREE.BufferAttribute(path, 3));
    const line = new THREE.Line(lineGeo, new THREE.LineBasicMaterial({ color: a.color || '#333333' }));
    scene.add(group); scene.add(line);
    return { name: a.name, group: group, line: line, meshes: meshes, poses: new Float32Array(bytes(a.poses)), color: a.color || '#777777' };
  });
  const controls = new THREE.OrbitControls(camera, canvas);
  controls.target.copy(target); controls.update();
  const slider = document.getElementById('slider'), label = document.getElementById('time');
  slider.max = String(T - 1);
  let frame = 0;
  function show(k) {
    frame = Math.max(0, Math.min(T - 1, k | 0));
    for (const a of arms) {
      for (let j = 0; j < S; j++) {
        const o = (frame * S + j) * 7, p = a.poses;
        a.meshes[j].position.set(p[o], p[o + 1], p[o + 2]);
        a.meshes[j].quaternion.set(p[o + 3], p[o + 4], p[o + 5], p[o + 6]);
      }
    }
    slider.value = String(frame);
    label.textContent = 't = ' + D.times[frame].toFixed(3) + ' s';
    renderer.render(scene, camera);
  }
  controls.addEventListener('change', () => renderer.render(scene, camera));
  const box = document.getElementById('arms');
  for (const a of arms) {
    const l = document.createElement('label'), c = document.createElement('input'), sw = document.createElement('span');
    c.type = 'checkbox'; c.checked = true; sw.className = 'swatch'; sw.style.background = a.color;
    c.addEventListener('change', () => { a.group.visible = c.checked; a.line.visible = c.checked; renderer.render(scene, camera); });
    l.appendChild(c); l.appendChild(sw); l.appendChild(document.createTextNode(a.name)); box.appendChild(l);
  }
  let playing = true, last = null, clock = D.times[0];
  const button = document.getElementById('play'), speed = document.getElementById('speed');
  button.addEventListener('click', () => { playing = !playing; button.textContent = playing ? 'pause' : 'play'; last = null; });
  slider.addEventListener('input', () => { playing = false; button.textContent = 'play'; show(+slider.value); clock = D.times[frame]; });
  function tick(now) {
    if (playing) {
      if (last !== null) clock += (now - last) / 1000 * (+speed.value);
      last = now;
      if (clock > D.times[T - 1]) clock = D.times[0];
      let k = frame; while (k < T - 1 && D.times[k + 1] <= clock) k++; if (D.times[k] > clock) k = 0;
      while (k < T - 1 && D.times[k + 1] <= clock) k++;
      if (k !== frame) show(k);
    } else { last = null; }
    requestAnimationFrame(tick);
  }
  show(0);
  requestAnimationFrame(tick);
  window.replay = { frames: T, show: (k) => { playing = false; button.textContent = 'play'; show(k); }, ready: true };
})();
"""


def write_replay(folder, geo: ArmGeometry, t, runs: dict, reference, title: str) -> str:
    from .._io import write_text

    write_text(folder / "replay.html", replay_page(replay_data(geo, t, runs, reference, title)))
    return "replay.html"


__all__ = ["write_replay", "replay_data", "replay_page", "frame_indices"]
