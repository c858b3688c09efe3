"""The arm animation as self-contained HTML: SVG panels and a small player script fed with the sampled angles."""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from scara_cosim.sim.result_file import write_atomic

from .arm_frames import ArmFrames

__all__ = ["animation_fragment", "animation_page", "embedded_fragment", "write_animation_html"]

# Markers around the fragment in a page written here, so that a report embeds the player
# of a page written earlier without a second copy of the frames (embedded_fragment).
_BEGIN, _END = "<!-- arm-animation:begin -->", "<!-- arm-animation:end -->"

_STYLE = """
figure.arm-animation { margin: 1rem 0 1.6rem; font: 0.85rem system-ui, sans-serif; }
.arm-animation .arm-bar { display: flex; gap: 0.8rem; align-items: center; margin-bottom: 0.3rem; }
.arm-animation .arm-bar input { flex: 1; min-width: 6rem; }
.arm-animation .arm-panels { display: grid; gap: 0.5rem;
  grid-template-columns: repeat(auto-fit, minmax(11rem, 1fr)); }
.arm-animation .arm-panel { border: 1px solid #ddd; padding: 0.2rem; min-width: 0; }
.arm-animation .arm-panel svg { display: block; width: 100%; height: auto; }
.arm-animation .arm-label { font-weight: 600; text-align: center; }
.arm-animation .arm-note { color: #b00; text-align: center; min-height: 1.2em; }
.arm-animation figcaption { font-style: italic; margin-top: 0.3rem; }
"""

# Draws every frame of each `figure.arm-animation` not yet started, from the JSON in its
# <script type="application/json">; the figure's data-frame and data-time say where it is.
_SCRIPT = """
(function () {
  const NS = 'http://www.w3.org/2000/svg';
  function el(parent, name, attrs) {
    const e = document.createElementNS(NS, name);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    parent.appendChild(e); return e;
  }
  function start(fig) {
    fig.dataset.ready = '1';
    const d = JSON.parse(fig.querySelector('script[type="application/json"]').textContent);
    const [x0, x1, y0, y1] = d.bounds, w = x1 - x0, h = y1 - y0, u = Math.max(w, h) / 100;
    const panels = d.panels.map(function (p, i) {
      const svg = fig.querySelectorAll('.arm-panel svg.arm-plane')[i];
      svg.setAttribute('viewBox', [x0, -y1, w, h].join(' '));
      const g = el(svg, 'g', {transform: 'scale(1,-1)'});
      el(g, 'polyline', {points: d.flower.map(q => q.join(',')).join(' '), fill: 'none',
         stroke: '#999', 'stroke-width': u * 0.5, 'stroke-dasharray': [u * 2, u].join(' ')});
      const path = el(g, 'polyline', {fill: 'none', stroke: '#1f77b4', 'stroke-width': u * 0.7});
      const arm = el(g, 'polyline', {fill: 'none', stroke: '#333', 'stroke-width': u * 2,
         'stroke-linecap': 'round', 'stroke-linejoin': 'round'});
      const joints = [0, 1].map(() => el(g, 'circle', {r: u * 1.6, fill: '#fff',
         stroke: '#333', 'stroke-width': u * 0.6}));
      const target = el(g, 'circle', {r: u * 1.2, fill: '#d62728'});
      const bars = fig.querySelectorAll('.arm-panel svg.arm-torque')[i];
      const rects = [0, 1].map(j => el(bars, 'rect', {y: 4 + 16 * j, height: 10, fill: '#ff7f0e'}));
      const texts = bars.querySelectorAll('text.arm-value');
      const note = fig.querySelectorAll('.arm-panel .arm-note')[i];
      return {p, path, arm, joints, target, rects, texts, note, trace: []};
    });
    const slider = fig.querySelector('input[type=range]');
    const button = fig.querySelector('button');
    const clock = fig.querySelector('.arm-time');
    const n = d.times.length;
    let k = 0, playing = true;
    function pose(q) {
      const ex = d.l1 * Math.cos(q[0]), ey = d.l1 * Math.sin(q[0]);
      return [ex, ey, ex + d.l2 * Math.cos(q[0] + q[1]), ey + d.l2 * Math.sin(q[0] + q[1])];
    }
    function draw() {
      const t = d.times[k];
      for (const s of panels) {
        const [ex, ey, tx, ty] = pose(s.p.q[k]);
        s.arm.setAttribute('points', `0,0 ${ex},${ey} ${tx},${ty}`);
        s.joints[0].setAttribute('cx', 0); s.joints[0].setAttribute('cy', 0);
        s.joints[1].setAttribute('cx', ex); s.joints[1].setAttribute('cy', ey);
        s.target.setAttribute('cx', s.p.target[k][0]); s.target.setAttribute('cy', s.p.target[k][1]);
        const pts = [];
        for (let j = 0; j <= k; j++) { const e = pose(s.p.q[j]); pts.push(e[2] + ',' + e[3]); }
        s.path.setAttribute('points', pts.join(' '));
        s.p.torque[k].forEach(function (tau, j) {
          // a log scale shared by every panel: 1 N.m and 1000 N.m both show
          const len = Math.min(Math.log1p(Math.abs(tau)) / Math.log1p(d.torque_scale), 1) * 60;
          s.rects[j].setAttribute('x', tau < 0 ? 85 - len : 85);
          s.rects[j].setAttribute('width', len);
          s.texts[j].textContent = tau.toPrecision(3) + ' N\u00b7m';
        });
        s.note.textContent = t > s.p.t_last ? `run ended at ${s.p.t_last.toFixed(2)} s` : '';
      }
      clock.textContent = `t = ${t.toFixed(2)} s`;
      slider.value = k; fig.dataset.frame = k; fig.dataset.time = t;
    }
    slider.max = n - 1;
    slider.addEventListener('input', function () { k = +slider.value; draw(); });
    button.addEventListener('click', function () {
      playing = !playing; button.textContent = playing ? 'pause' : 'play';
    });
    draw();
    setInterval(function () { if (playing) { k = (k + 1) % n; draw(); } }, 1000 / d.fps);
  }
  document.querySelectorAll('figure.arm-animation:not([data-ready])').forEach(start);
})();
"""


def _rounded(a: np.ndarray, digits: int) -> list:
    """Nested lists of ``a`` at ``digits`` decimals: the page carries no more than it shows."""
    return np.round(np.asarray(a, float), digits).tolist()


def _data(frames: ArmFrames) -> dict:
    """What the player reads: frame times, link lengths, the flower and each panel's frames."""
    x0, x1, y0, y1 = frames.bounds()
    pad = 0.05 * max(x1 - x0, y1 - y0)
    return {"fps": frames.fps, "times": _rounded(frames.times, 4), "l1": frames.l1,
            "l2": frames.l2, "bounds": [x0 - pad, x1 + pad, y0 - pad, y1 + pad],
            "flower": _rounded(frames.flower, 4), "torque_scale": frames.torque_scale,
            "panels": [{"q": _rounded(p.q, 5), "torque": _rounded(p.torque, 3),
                        "target": _rounded(p.target, 4), "t_last": p.t_last}
                       for p in frames.panels]}


def _panel(label: str) -> str:
    """One panel's markup: its label, the plane, the torque bars (drawn by the script)."""
    bars = "".join(
        f'<text x="2" y="{13 + 16 * j}" font-size="10">&#964;{j + 1}</text>'
        f'<text class="arm-value" x="199" y="{13 + 16 * j}" font-size="9" '
        'text-anchor="end"></text>' for j in range(2))
    return (f'<div class="arm-panel"><div class="arm-label">{html.escape(label)}</div>'
            f'<svg class="arm-plane" role="img" aria-label="{html.escape(label)}"></svg>'
            '<svg class="arm-torque" viewBox="0 0 200 36">'
            '<line x1="85" x2="85" y1="0" y2="36" stroke="#999"/>'
            f'{bars}</svg><div class="arm-note"></div></div>')


def animation_fragment(frames: ArmFrames, caption: str) -> str:
    """The player as one ``<figure>`` (its style, markup, frames and script): a page
    embeds it as it is, and several in one page play each on its own."""
    data = json.dumps(_data(frames), separators=(",", ":")).replace("</", "<\\/")
    panels = "".join(_panel(p.label) for p in frames.panels)
    return (f'{_BEGIN}<figure class="arm-animation"><style>{_STYLE}</style>'
            '<div class="arm-bar"><button type="button">pause</button>'
            '<input type="range" min="0" value="0" aria-label="frame">'
            '<span class="arm-time"></span></div>'
            f'<div class="arm-panels">{panels}</div>'
            f'<figcaption>{html.escape(caption)}</figcaption>'
            f'<script type="application/json">{data}</script>'
            f"<script>{_SCRIPT}</script></figure>{_END}")


def animation_page(frames: ArmFrames, title: str, caption: str) -> str:
    """A page that plays the animation on its own: no network, no other file."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{html.escape(title)}</title></head>"
            '<body style="max-width: 72rem; margin: 1rem auto; padding: 0 1rem">'
            f"<h1 style=\"font: 600 1.2rem system-ui, sans-serif\">{html.escape(title)}</h1>"
            f"{animation_fragment(frames, caption)}</body></html>\n")


def write_animation_html(frames: ArmFrames, path: str | Path, title: str,
                         caption: str) -> Path:
    """Write :func:`animation_page` to ``path``, whole or not at all; returns it."""
    text = animation_page(frames, title, caption)
    return write_atomic(path, lambda f: f.write(text))


def embedded_fragment(page: str | Path, caption: str | None = None) -> str:
    """The player of a page :func:`write_animation_html` wrote, for another page to embed,
    with ``caption`` (HTML) in place of its own when given.

    Raises
    ------
    ValueError
        If the page holds no player.
    """
    text = Path(page).read_text(encoding="utf-8")
    begin, end = text.find(_BEGIN), text.find(_END)
    if begin < 0 or end < begin:
        raise ValueError(f"{page}: no arm animation in it")
    fragment = text[begin:end + len(_END)]
    if caption is None:
        return fragment
    head, _, rest = fragment.partition("<figcaption>")
    return f"{head}<figcaption>{caption}</figcaption>{rest.partition('</figcaption>')[2]}"
