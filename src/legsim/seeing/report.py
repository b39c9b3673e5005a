"""A self-contained HTML report of a run: one file that opens from disk, no network, no server.

It holds the summary figures, the resolved configuration, every plot (PNG, embedded),
the video (MP4, embedded) and an interactive 3D replay of the run: the trunk blocks and
legs moving along the recorded trajectory, drawn on a 2-D canvas with a perspective
camera that follows the robot (drag to orbit), with play / pause, a time slider and a
toggle for the ground-force arrows. The replay's data are the recorded states, sampled
at ``replay_fps``; its JavaScript is written here (no library), so the page needs
nothing but a browser.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
import warnings
from pathlib import Path

import numpy as np

__all__ = ["replay_data", "build_report"]


def _block_geom(m, body: int) -> int:
    """The geom that draws a trunk block in the replay: its first box (an imported trunk may have
    other shapes first), else its first geom (drawn as its bounding box)."""
    import mujoco

    own = np.flatnonzero(m.geom_bodyid == body)
    boxes = [g for g in own if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
    return int(boxes[0] if boxes else own[0])


def replay_data(result, fps: float = 30.0) -> dict:
    """Poses for the replay, sampled at ``fps``: blocks (centre, rotation), legs (hip, knee, foot), forces.

    Returns a JSON-ready dict: ``t`` (k,), ``blocks`` (k, B, 12: centre xyz then the rotation
    matrix row-major), ``half`` (B, 3) block half sizes, ``legs`` (k, L, 9: hip, knee, foot),
    ``force`` (k, L, 3) N, ``contact`` (k, L), ``weight`` N, ``ground``: the terrain's heights
    ``z`` (nx, ny) on a 0.1 m grid from ``(x0, y0)`` around the run, ``prints``: one footprint
    per stance ``[x, y, surface z, deepest penetration, t_start, t_end]`` (the soil's deformation,
    drawn shaded by depth as in the video). Positions in m, world frame.
    """
    import mujoco

    from legsim.robots.model import build_model
    from legsim.seeing.video import footprints

    cfg = result.config()
    robot = build_model(cfg)
    m = robot.model
    d = mujoco.MjData(m)
    sig = result.signals
    t_rec = sig["time"]
    span = float(t_rec[-1] - t_rec[0]) if t_rec.size else 0.0
    times = t_rec[0] + np.arange(int(np.floor(span * fps + 1e-9)) + 1) / fps
    idx = np.minimum(np.searchsorted(t_rec, times - 1e-9), t_rec.size - 1)
    hips = [m.joint(f"hip_{i + 1}").id for i in range(robot.n_legs)]
    knees = [m.joint(f"knee_{i + 1}").id for i in range(robot.n_legs)]
    geoms = [_block_geom(m, b) for b in robot.block_bodies]
    blocks, legs = [], []
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    for i in idx:
        mujoco.mj_setState(m, d, result.state[i], spec)
        mujoco.mj_kinematics(m, d)
        blocks.append(np.concatenate([d.geom_xpos[geoms], d.geom_xmat[geoms]], axis=1).round(5).tolist())
        legs.append(
            np.concatenate([d.xanchor[hips], d.xanchor[knees], d.site_xpos[robot.foot_sites]], axis=1).round(5).tolist()
        )
    com = sig["com_pos"][idx] if len(idx) else np.zeros((1, 3))
    lo, hi = np.floor(com[:, :2].min(axis=0) - 3.0), np.ceil(com[:, :2].max(axis=0) + 3.0)
    step = 0.1
    gx = np.arange(lo[0], hi[0] + 1e-9, step)
    gy = np.arange(lo[1], hi[1] + 1e-9, step)
    heights = robot.terrain.height(*np.meshgrid(gx, gy, indexing="ij"))  # (nx, ny), m
    return {
        "ground": {"x0": float(gx[0]), "y0": float(gy[0]), "step": step, "z": np.round(heights, 4).tolist()},
        "t": np.round(times, 4).tolist(),
        "blocks": blocks,
        "half": np.array(
            [m.geom_size[g] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX else m.geom_aabb[g, 3:] for g in geoms]
        )
        .round(5)
        .tolist(),
        "legs": legs,
        "force": np.round(sig["foot_force"][idx], 2).tolist(),
        "contact": sig["contact"][idx].astype(int).tolist(),
        "radius": float(cfg.robot.legs.radius),
        "prints": [
            [
                round(fp.x, 4),
                round(fp.y, 4),
                round(fp.z, 4),
                round(float(np.max(fp.depth)), 7),
                round(fp.start, 3),
                round(fp.end, 3),
            ]
            for fp in footprints(sig)
        ],
        "weight": float(result.summary.get("total_mass_kg", 40.0) * 9.81),
    }


_SUMMARY_ROWS = [
    ("status", "status", ""),
    ("distance_m", "distance", "m"),
    ("mean_forward_speed_mps", "mean speed", "m/s"),
    ("energy_per_distance_Jpm", "E_av (energy per distance)", "J/m"),
    ("cost_of_transport", "cost of transport", ""),
    ("tracking_rms_rad", "tracking error (RMS)", "rad"),
    ("stride_frequency_hz", "stride frequency", "Hz"),
    ("duty_factor", "duty factor per leg", ""),
    ("hip_trajectory_error_mean_m", "hip trajectory error", "m"),
    ("stability_margin_mean_m", "stability margin (mean)", "m"),
    ("min_body_height_m", "min body height", "m"),
    ("max_penetration_m", "max soil penetration", "m"),
    ("peak_joint_torque_Nm", "peak joint torque", "N m"),
    ("fell_at_s", "fell at", "s"),
    ("fall_direction", "fall direction", ""),
    ("total_mass_kg", "total mass", "kg"),
    ("duration_s", "simulated", "s"),
    ("wall_time_s", "wall time", "s"),
]


def build_report(
    directory: str | Path, out: str | Path | None = None, video: bool = True, replay_fps: float = 30.0
) -> Path:
    """Write ``report.html`` for a result directory (or ``out``); returns its path.

    Args:
        video: embed the run's video (:func:`legsim.seeing.video.run_video`: the one ``legsim video``
            wrote, whatever its name, or a video in DIR), rendering ``DIR/video.mp4`` first
            (480 x 360, 20 fps) if there is none.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from legsim.result import Result
    from legsim.result import format_value as _fmt
    from legsim.seeing.plots import plot_all

    directory = Path(directory)
    result = Result.load(directory)
    s = result.summary
    rows = "\n".join(
        f"<tr><th>{html.escape(label)}</th><td>{html.escape(_fmt(s.get(key)))}</td><td>{html.escape(unit)}</td></tr>"
        for key, label, unit in _SUMMARY_ROWS
        if key in s
    )
    figures = []
    for name, fig in plot_all(result).items():
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        plt.close(fig)
        figures.append(
            f'<figure><img alt="{name}" src="data:image/png;base64,'
            f'{base64.b64encode(buf.getvalue()).decode()}"><figcaption>{name}</figcaption></figure>'
        )
    video_html = "<p>(no video: report built with --no-video)</p>"
    if video:
        from legsim.seeing.video import VideoError, run_video, write_video

        try:
            path = run_video(directory)
            if path is None:
                path = write_video(result, directory / "video.mp4", fps=20, width=480, height=360)
            data64 = base64.b64encode(path.read_bytes()).decode()
            if path.suffix.lower() == ".gif":
                video_html = f'<img id="video" alt="video" width="640" src="data:image/gif;base64,{data64}">'
            else:
                video_html = (
                    '<video id="video" controls muted playsinline width="640" '
                    f'src="data:video/mp4;base64,{data64}"></video>'
                )
        except VideoError as e:  # no OpenGL here: the rest of the report is still worth having
            warnings.warn(f"report without video: {e}", stacklevel=2)
            video_html = f"<p>(no video: {html.escape(str(e))})</p>"
    data = json.dumps(replay_data(result, replay_fps), separators=(",", ":"))
    page = _TEMPLATE.format(
        title=html.escape(s.get("name", "legsim run")),
        status=html.escape(str(s.get("status"))),
        rows=rows,
        config=html.escape(result.config_toml),
        figures="\n".join(figures),
        video=video_html,
        data=data.replace("</", "<\\/"),
        script=_SCRIPT,
    )
    out = Path(out) if out is not None else directory / "report.html"
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_text(page)
    os.replace(tmp, out)  # a partial page never looks like the report
    return out


_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{title} - legsim report</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1100px; color: #222; }}
h1 {{ margin-bottom: 0.2em; }} h2 {{ border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.6em; }}
table.summary th {{ text-align: left; font-weight: normal; color: #555; padding-right: 1.5em; }}
table.summary td {{ font-variant-numeric: tabular-nums; padding-right: 0.5em; }}
pre {{ background: #f6f6f6; padding: 0.8em; overflow: auto; max-height: 28em; font-size: 12px; }}
figure {{ margin: 0.6em 0; }} figure img {{ max-width: 100%; }} figcaption {{ color: #666; font-size: 0.9em; }}
#replay canvas {{ border: 1px solid #bbb; background: linear-gradient(#bcd4ea, #f4f6fa); cursor: grab; }}
#controls {{ display: flex; gap: 1em; align-items: center; margin: 0.4em 0; }}
#slider {{ flex: 1; }}
</style></head>
<body>
<h1>{title}</h1>
<p>legsim run, status <b>{status}</b>.</p>
<h2>Summary</h2>
<table class="summary">{rows}</table>
<h2>3D replay</h2>
<div id="replay">
<canvas id="view" width="960" height="480"></canvas>
<div id="controls">
<button id="play" type="button">Play</button>
<input id="slider" type="range" min="0" max="0" value="0" step="1">
<span id="time">t = 0.00 s</span>
<label><input id="forces" type="checkbox" checked> force arrows</label>
</div>
<p style="color:#666;font-size:0.9em">Drag to orbit the camera. Arrows: ground reaction force at each foot in contact
(their length is 0.5 m per robot weight).</p>
</div>
<h2>Video</h2>
{video}
<h2>Plots</h2>
{figures}
<h2>Resolved configuration</h2>
<pre>{config}</pre>
<script id="replay-data" type="application/json">{data}</script>
<script>{script}</script>
</body></html>
"""

_SCRIPT = r"""
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("replay-data").textContent);
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const slider = document.getElementById("slider");
  const play = document.getElementById("play");
  const timeLabel = document.getElementById("time");
  const forces = document.getElementById("forces");
  const n = D.t.length;
  slider.max = String(n - 1);
  let frame = 0, playing = false, last = null, yaw = -1.2, pitch = 0.35, dist = 2.4, drawn = 0;

  function centre(k) {
    const b = D.blocks[k];
    let c = [0, 0, 0];
    for (const blk of b) { c[0] += blk[0] / b.length; c[1] += blk[1] / b.length; c[2] += blk[2] / b.length; }
    return c;
  }
  function camera(k) {
    const c = centre(k);
    const eye = [c[0] + dist * Math.cos(pitch) * Math.cos(yaw), c[1] + dist * Math.cos(pitch) * Math.sin(yaw),
                 c[2] + dist * Math.sin(pitch)];
    const f = norm(sub(c, eye)), r = norm(cross(f, [0, 0, 1])), u = cross(r, f);
    return { eye, f, r, u };
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }
  function project(cam, p) {
    const v = sub(p, cam.eye), z = dot(v, cam.f);
    if (z < 0.05) return null;
    const s = canvas.height * 1.1 / z;
    return [canvas.width / 2 + dot(v, cam.r) * s, canvas.height / 2 - dot(v, cam.u) * s, z];
  }
  function line(cam, a, b, color, width) {
    const p = project(cam, a), q = project(cam, b);
    if (!p || !q) return;
    ctx.strokeStyle = color; ctx.lineWidth = width; ctx.beginPath();
    ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
  }
  function drawGround(cam, c) {
    // the terrain's grid lines (every 0.2 m) within 3 m of the robot, at the terrain's heights
    const g = D.ground, span = 3.0, every = 2, color = "rgba(110,90,60,0.35)";
    const nx = g.z.length, ny = g.z[0].length;
    const i0 = Math.max(0, Math.floor((c[0] - span - g.x0) / g.step)), i1 = Math.min(nx - 1, Math.ceil((c[0] + span - g.x0) / g.step));
    const j0 = Math.max(0, Math.floor((c[1] - span - g.y0) / g.step)), j1 = Math.min(ny - 1, Math.ceil((c[1] + span - g.y0) / g.step));
    const P = (i, j) => [g.x0 + i * g.step, g.y0 + j * g.step, g.z[i][j]];
    for (let i = i0; i <= i1; i++) for (let j = j0; j <= j1; j++) {
      if (i % every === 0 && j < j1) line(cam, P(i, j), P(i, j + 1), color, 1);
      if (j % every === 0 && i < i1) line(cam, P(i, j), P(i + 1, j), color, 1);
    }
  }
  function drawPrints(cam, t) {
    // one footprint per stance so far, yellow (no penetration) to dark red (the run's deepest)
    const deepest = Math.max(1e-9, ...D.prints.map(p => p[3]));
    for (const [x, y, z, depth, t0, t1] of D.prints) {
      if (t0 > t) continue;
      const f = Math.min(1, depth / deepest), now = t <= t1;
      const pts = [];
      for (let a = 0; a < 12; a++) {
        const q = project(cam, [x + D.radius * Math.cos(a * Math.PI / 6), y + D.radius * Math.sin(a * Math.PI / 6), z]);
        if (!q) { pts.length = 0; break; }
        pts.push(q);
      }
      if (!pts.length) continue;
      ctx.fillStyle = `rgba(${Math.round(255 - 115 * f)},${Math.round(217 * (1 - f))},${Math.round(51 * (1 - f))},${now ? 0.9 : 0.4})`;
      ctx.beginPath(); ctx.moveTo(pts[0][0], pts[0][1]); for (const q of pts.slice(1)) ctx.lineTo(q[0], q[1]);
      ctx.closePath(); ctx.fill();
    }
  }
  function boxFaces(blk, half) {
    const c = [blk[0], blk[1], blk[2]], R = blk.slice(3);
    const corner = (sx, sy, sz) => {
      const l = [sx * half[0], sy * half[1], sz * half[2]];
      return [c[0] + R[0] * l[0] + R[1] * l[1] + R[2] * l[2], c[1] + R[3] * l[0] + R[4] * l[1] + R[5] * l[2],
              c[2] + R[6] * l[0] + R[7] * l[1] + R[8] * l[2]];
    };
    const v = [];
    for (const sx of [-1, 1]) for (const sy of [-1, 1]) for (const sz of [-1, 1]) v.push(corner(sx, sy, sz));
    return [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]].map(f => f.map(i => v[i]));
  }
  function draw() {
    const k = frame, cam = camera(k), c = centre(k);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    drawGround(cam, c);
    drawPrints(cam, D.t[k]);
    const items = [];
    D.blocks[k].forEach((blk, b) => {
      for (const face of boxFaces(blk, D.half[b])) {
        const pts = face.map(p => project(cam, p));
        if (pts.some(p => !p)) continue;
        const depth = pts.reduce((s, p) => s + p[2], 0) / 4;
        const e1 = sub(face[1], face[0]), e2 = sub(face[3], face[0]), nrm = norm(cross(e1, e2));
        const shade = 0.55 + 0.45 * Math.abs(dot(nrm, norm([0.3, -0.5, 1])));
        items.push({ depth, draw: () => {
          ctx.fillStyle = `rgb(${Math.round(60 * shade)},${Math.round(110 * shade)},${Math.round(200 * shade)})`;
          ctx.strokeStyle = "rgba(20,30,60,0.6)"; ctx.lineWidth = 1; ctx.beginPath();
          ctx.moveTo(pts[0][0], pts[0][1]); for (const p of pts.slice(1)) ctx.lineTo(p[0], p[1]);
          ctx.closePath(); ctx.fill(); ctx.stroke(); } });
      }
    });
    D.legs[k].forEach((leg, i) => {
      const hip = leg.slice(0, 3), knee = leg.slice(3, 6), foot = leg.slice(6, 9);
      const p = project(cam, knee);
      items.push({ depth: p ? p[2] - 0.05 : 0, draw: () => {
        line(cam, hip, knee, "#555", 7); line(cam, knee, foot, "#777", 6);
        const q = project(cam, foot);
        if (q) { ctx.fillStyle = D.contact[k][i] ? "#c0392b" : "#333"; ctx.beginPath();
                 ctx.arc(q[0], q[1], 4, 0, 2 * Math.PI); ctx.fill(); } } });
    });
    items.sort((a, b) => b.depth - a.depth).forEach(it => it.draw());
    if (forces.checked) {
      const scale = 0.5 / D.weight;
      D.legs[k].forEach((leg, i) => {
        if (!D.contact[k][i]) return;
        const foot = leg.slice(6, 9), f = D.force[k][i];
        const tip = [foot[0] + f[0] * scale, foot[1] + f[1] * scale, foot[2] + f[2] * scale];
        line(cam, foot, tip, "#1e9e3a", 3);
        const p = project(cam, tip);
        if (p) { ctx.fillStyle = "#1e9e3a"; ctx.beginPath(); ctx.arc(p[0], p[1], 4, 0, 2 * Math.PI); ctx.fill(); }
      });
    }
    slider.value = String(k);
    timeLabel.textContent = "t = " + D.t[k].toFixed(2) + " s";
    drawn += 1;
  }
  let clock = D.t[0];
  function tick(now) {
    if (!playing) return;
    if (last !== null) clock += (now - last) / 1000;
    last = now;
    if (clock > D.t[n - 1]) clock = D.t[0];  // loop
    let k = 0;
    while (k < n - 1 && D.t[k + 1] <= clock) k++;
    frame = k;
    draw();
    requestAnimationFrame(tick);
  }
  play.addEventListener("click", () => {
    playing = !playing; play.textContent = playing ? "Pause" : "Play"; last = null;
    if (playing) requestAnimationFrame(tick);
  });
  slider.addEventListener("input", () => { frame = Number(slider.value); clock = D.t[frame]; draw(); });
  forces.addEventListener("change", draw);
  let drag = null;
  canvas.addEventListener("mousedown", e => { drag = [e.clientX, e.clientY]; });
  window.addEventListener("mouseup", () => { drag = null; });
  window.addEventListener("mousemove", e => {
    if (!drag) return;
    yaw -= (e.clientX - drag[0]) * 0.01; pitch = Math.max(0.05, Math.min(1.4, pitch + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY]; draw();
  });
  canvas.addEventListener("wheel", e => { e.preventDefault(); dist = Math.max(0.6, Math.min(8, dist * (e.deltaY > 0 ? 1.1 : 0.9))); draw(); });
  window.legsimReplay = {
    frames: n,
    state: () => ({ frame, playing, time: D.t[frame], base: D.blocks[frame][0].slice(0, 3), drawn }),
  };
  draw();
})();
"""
