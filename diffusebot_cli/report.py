"""``diffusebot report``: one self-contained HTML page for a run's artifacts, opened offline.

Each artifact becomes a section: robots and designs as interactive 3D particle views coloured by
actuator group (orbit, zoom), rollouts as the same view with a time slider and play button,
samples as a sheet, embed-opt and co-design histories as curves, a design's x0_hat across
diffusion time as a strip, a table folder's tables and charts, and every artifact's provenance
(kind, seed, parents with hashes, the resolved recipe). The 3D views use three.js r140 and its
TrackballControls as trimesh bundles them for its own offline viewer (MIT; read from trimesh's
``templates/viewer.zip`` at run time); data and pictures are inlined (positions quantised to 16
bits, base64), so the page makes no network request. The page sets ``data-status`` on ``<body>``
to ``ready`` once every view has rendered (``error: ...`` on a script error), for browser tests.
"""

from __future__ import annotations

import base64
import html
import io
import json
import re
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from diffusebot_cli import __version__
from diffusebot_cli.artifacts import Artifact, read_artifact, sha256_file
from diffusebot_cli.errors import DiffusebotError

# playback limits that keep a demo report well under 5 MB
MAX_FRAMES = 50
MAX_PARTICLES = 3000
# actuator group colours (tab10), passive grey, objects orange
GROUP_COLOURS = np.array(
    [[31, 119, 180], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75], [227, 119, 194],
     [188, 189, 34], [23, 190, 207]], np.float32) / 255
PASSIVE, OBJECT = np.array([0.6, 0.6, 0.65], np.float32), np.array([1.0, 0.55, 0.1], np.float32)
_LIBRARY_END = "THREE.GLTFLoader=GLTFLoader;})();"


def three_js() -> str:
    """three.js with TrackballControls, as trimesh bundles them offline."""
    import trimesh.resources

    with zipfile.ZipFile(io.BytesIO(trimesh.resources.get_bytes("templates/viewer.zip"))) as z:
        template = z.read("viewer.html.template").decode("utf-8")
    start, end = template.find("<script>"), template.find(_LIBRARY_END)
    if start < 0 or end < 0:
        raise DiffusebotError("trimesh's bundled three.js viewer has changed; report needs trimesh 4.x")
    return template[start + len("<script>"): end + len(_LIBRARY_END)]


def _b64(arr: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(arr).tobytes()).decode("ascii")


def _quantised(positions: np.ndarray) -> dict:
    """(T, N, 3) positions as uint16 over their bounding box (0.1 mm on a 0.1 m scene), base64."""
    lo, hi = positions.reshape(-1, 3).min(0), positions.reshape(-1, 3).max(0)
    span = np.maximum(hi - lo, 1e-9)
    q = np.round((positions - lo) / span * 65535).astype("<u2")
    return {"lo": lo.tolist(), "span": span.tolist(), "data": _b64(q), "frames": int(positions.shape[0]),
            "n": int(positions.shape[1])}


def _colours(actuator: np.ndarray | None, body: np.ndarray | None, n: int) -> str:
    out = np.tile(PASSIVE, (n, 1))
    if actuator is not None:
        on = actuator >= 0
        out[on] = GROUP_COLOURS[actuator[on] % len(GROUP_COLOURS)]
    if body is not None:
        out[body > 0] = OBJECT
    return _b64(out.astype("<f4"))


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _curves(title: str, x: np.ndarray, series: dict[str, np.ndarray], xlabel: str, invert_x: bool = False) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 3.0))
    for name, y in series.items():
        ax.plot(x, y, marker="o", ms=3, label=name)
    ax.set_xlabel(xlabel)
    ax.set_title(title, fontsize=10)
    if invert_x:
        ax.invert_xaxis()
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _png(fig)


def _strip(x0_hat: np.ndarray, t: np.ndarray) -> str:
    """x0_hat at each co-design step as small side views (x right, y up)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(x0_hat), figsize=(1.6 * len(x0_hat), 1.8), squeeze=False)
    for ax, pts, step in zip(axes[0], x0_hat, t):
        ax.scatter(pts[:, 0], pts[:, 1], s=1, c=pts[:, 2], cmap="viridis")
        ax.set_title(f"t = {int(step)}", fontsize=8)
        ax.set_aspect("equal")
        ax.axis("off")
    return _png(fig)


def _sheet(points: np.ndarray) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = min(len(points), 8)
    fig, axes = plt.subplots(1, k, figsize=(1.8 * k, 1.9), squeeze=False, subplot_kw={"projection": "3d"})
    for i, ax in enumerate(axes[0]):
        p = points[i]
        ax.scatter(p[:, 0], p[:, 2], p[:, 1], s=1, c=p[:, 1], cmap="viridis")  # y up
        ax.set_title(f"sample {i}", fontsize=8)
        ax.set_axis_off()
    return _png(fig)


def _provenance(art: Artifact) -> str:
    rows = [("kind", art.kind), ("file", f"{art.path} (sha256 {sha256_file(art.path)[:16]}...)"),
            ("seed", "none" if art.seed is None else str(art.seed))]
    for key in ("created_by", "task", "method", "score", "schema_version", "wall_s"):
        if key in art.attrs:
            rows.append((key, str(art.attrs[key])))
    if "history/wall_s" in art.data:
        rows.append(("wall time", f"{float(np.nansum(art.data['history/wall_s'])):.0f} s over "
                                  f"{len(art.data['history/wall_s'])} epochs"))
    parents = "<br>".join(f"{html.escape(str(p.get('path', '')))} <code>{html.escape(str(p.get('sha256', ''))[:16])}</code>"
                          for p in art.parents) or "none"
    cells = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    recipe = html.escape(yaml.safe_dump(art.config, sort_keys=False)) if art.config else "(none)"
    return (f"<table class='prov'>{cells}<tr><th>parents</th><td>{parents}</td></tr></table>"
            f"<details><summary>resolved recipe</summary><pre>{recipe}</pre></details>")


def _bold(text: str) -> str:
    return re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text)


def _markdown_tables(text: str) -> str:
    """The Markdown of ``diffusebot table``: paragraphs and pipe tables as HTML."""
    out, rows = [], []

    def flush():
        if rows:
            head, body = rows[0], [r for r in rows[2:]]
            out.append("<table class='data'><tr>" + "".join(f"<th>{c}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in body) + "</table>")
            rows.clear()

    for line in text.splitlines():
        if line.startswith("|"):
            cells = [html.escape(c.strip()) for c in line.strip().strip("|").split("|")]
            rows.append([_bold(c) for c in cells])
        else:
            flush()
            if line.strip():
                out.append(f"<p>{_bold(html.escape(line))}</p>")
    flush()
    return "\n".join(out)


class _Page:
    def __init__(self):
        self.sections: list[str] = []
        self.views: list[dict] = []

    def view(self, title: str, positions: np.ndarray, colours: str, playback: bool) -> str:
        vid = f"view{len(self.views)}"
        self.views.append({"id": vid, "positions": _quantised(positions), "colours": colours, "playback": playback})
        controls = (f"<div class='playback'><button id='{vid}-play'>play</button> frame "
                    f"<input type='range' id='{vid}-slider' min='0' max='{positions.shape[0] - 1}' value='0'> "
                    f"<span id='{vid}-frame'>0</span></div>") if playback else ""
        hint = f"<p class='hint'>{html.escape(title)}: drag to orbit, scroll to zoom</p>"
        return f"<div class='view'><div class='canvas' id='{vid}'></div>{controls}{hint}</div>"

    def add(self, heading: str, body: str) -> None:
        self.sections.append(f"<section><h2>{html.escape(heading)}</h2>{body}</section>")


def _playback(positions: np.ndarray, body: np.ndarray, actuator: np.ndarray | None) -> tuple[np.ndarray, str]:
    """Frames and particles of a rollout, subsampled to the page's limits, and their colours (the
    robot's by actuator group when its labels are known, objects orange)."""
    frames = np.linspace(0, len(positions) - 1, min(len(positions), MAX_FRAMES)).astype(int)
    keep = np.linspace(0, positions.shape[1] - 1, min(positions.shape[1], MAX_PARTICLES)).astype(int)
    labels = None
    if actuator is not None and int((body == 0).sum()) >= len(actuator):
        labels = np.full(len(body), -1, np.int32)
        labels[: len(actuator)] = actuator
    return positions[frames][:, keep], _colours(None if labels is None else labels[keep], body[keep], len(keep))


def _artifact_section(page: _Page, art: Artifact, labels: dict[int, np.ndarray], simulate: bool) -> None:
    d, parts = art.data, []
    if art.kind in ("robot", "design"):
        pos = d["positions"].astype(np.float64)
        groups = int(d["actuator"].max()) + 1 if len(d["actuator"]) else 0
        title = f"{len(pos)} particles, {groups} actuator groups"
        labels[len(pos)] = d["actuator"]
        if simulate and art.config:  # its rollout under the stored recipe and controller, to play back
            from diffusebot_cli.sim.simulate import rollout_positions, simulate_artifact

            res = simulate_artifact(art.path)
            frames, colours = _playback(*rollout_positions(res), d["actuator"])
            parts.append(page.view(f"{title}; its rollout, metric {res.metric:.4f}", frames, colours, True))
        else:
            keep = np.linspace(0, len(pos) - 1, min(len(pos), MAX_PARTICLES)).astype(int)
            parts.append(page.view(title, pos[keep][None], _colours(d["actuator"][keep], None, len(keep)), False))
        if "history/t" in d and "history/score" in d:
            t = d["history/t"]
            falling = len(t) > 1 and t[0] > t[-1]  # co-design runs from t_max down
            curve = _curves("score along the design history", t, {"score": d["history/score"]},
                            "diffusion time t" if falling else "step", invert_x=falling)
            parts.append(f"<img src='{curve}'>")
        if "history/x0_hat" in d:
            parts.append(f"<p>x0_hat across diffusion time</p><img src='{_strip(d['history/x0_hat'], d['history/t'])}'>")
    elif art.kind == "rollout":
        pos, body = d["positions"].astype(np.float64), d["body"]
        # a robot given beside its rollout lends its actuator colours
        frames, colours = _playback(pos, body, labels.get(int((body == 0).sum())))
        parts.append(page.view(f"rollout, {len(pos)} frames ({len(frames)} shown)", frames, colours, True))
        if "metric" in art.attrs:
            parts.append(f"<p>metric: <b>{float(art.attrs['metric']):.4f}</b></p>")
    elif art.kind == "samples":
        parts.append(f"<img src='{_sheet(d['points'])}'>")
        parts.append(f"<p>{d['points'].shape[0]} samples of {d['points'].shape[1]} points; prompt: "
                     f"{html.escape(str(art.attrs.get('prompt', '')) or '(none)')}</p>")
    elif art.kind == "embedding":
        series = {k.split("/", 1)[1]: v for k, v in d.items()
                  if k in ("history/mean_score", "history/topk_mean_score", "history/max_score")}
        if series:
            epochs = np.arange(1, len(next(iter(series.values()))) + 1)
            parts.append(f"<img src='{_curves('embedding optimisation per epoch', epochs, series, 'epoch')}'>")
        parts.append(f"<p>|c| = {float(np.linalg.norm(d['embedding'])):.3f}</p>")
    video = art.path.with_suffix(".mp4")
    if video.exists():  # the rendered video beside it (a relative link: the page stays offline)
        parts.append(f"<p>video: <a href='{html.escape(video.name)}'>{html.escape(video.name)}</a></p>")
    parts.append(_provenance(art))
    page.add(f"{art.kind}: {art.path.name}", "".join(parts))


def _table_section(page: _Page, folder: Path) -> bool:
    found = False
    for md in sorted(folder.glob("table*.md")):
        body = _markdown_tables(md.read_text())
        chart = md.with_suffix(".png")
        if chart.exists():
            body += f"<img src='data:image/png;base64,{base64.b64encode(chart.read_bytes()).decode('ascii')}'>"
        page.add(f"{md.stem} ({folder})", body)
        found = True
    return found


def _inputs(paths: Sequence[Path]) -> tuple[list[Path], list[Path]]:
    files, tables = [], []
    for path in map(Path, paths):
        if not path.exists():
            raise DiffusebotError(f"{path}: no such file or folder")
        if path.is_dir():
            inside = sorted(path.glob("*.h5"))
            has_tables = any(path.glob("table*.md"))
            if not inside and not has_tables:
                raise DiffusebotError(f"{path}: holds no artifact (.h5) and no table; nothing to report")
            files += inside
            if has_tables:
                tables.append(path)
        else:
            files.append(path)
    return files, tables


def build_report(paths: Sequence[Path], simulate: bool = True) -> str:
    """The report page (HTML text) of artifacts and run or table folders. ``simulate``: a robot or
    design given without its rollout is simulated (its stored recipe and controller) to play back."""
    files, tables = _inputs(paths)
    arts = [read_artifact(f) for f in files]  # a non-artifact stops here, naming the file
    arts.sort(key=lambda a: {"robot": 0, "design": 0, "samples": 2, "embedding": 3}.get(a.kind, 1))
    with_rollout = {int((a.data["body"] == 0).sum()) for a in arts if a.kind == "rollout"}
    page, labels = _Page(), {}
    for art in arts:
        own = simulate and not (art.kind in ("robot", "design") and len(art.data["positions"]) in with_rollout)
        _artifact_section(page, art, labels, own)
    for folder in tables:
        _table_section(page, folder)
    data = json.dumps(page.views)
    head, rest = _TEMPLATE.split("@@THREE@@")  # three.js itself is inserted last, unsearched
    head = head.replace("@@VERSION@@", __version__).replace("@@SECTIONS@@", "\n".join(page.sections))
    return head + three_js() + rest.replace("@@DATA@@", data)


def write_report(paths: Sequence[Path], out: Path, simulate: bool = True) -> Path:
    """Write :func:`build_report` to ``out`` atomically."""
    from diffusebot_cli.artifacts import atomic_path

    text = build_report(paths, simulate)
    with atomic_path(out) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(out)


_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>diffusebot report</title>
<style>
body{font-family:system-ui,sans-serif;margin:24px;color:#222;max-width:1100px}
section{border-top:1px solid #ddd;padding:8px 0 16px}
.canvas{width:640px;height:420px;border:1px solid #ccc;background:#fafafa}
.hint{color:#777;font-size:12px;margin:4px 0}
table.prov th{text-align:left;padding-right:12px;color:#555;font-weight:normal}
table.data{border-collapse:collapse;font-size:13px}table.data td,table.data th{border:1px solid #ccc;padding:3px 6px}
pre{font-size:11px;background:#f4f4f4;padding:8px;max-height:320px;overflow:auto}
img{max-width:100%}
</style></head>
<body data-status="loading">
<h1>diffusebot report</h1><p class="hint">diffusebot @@VERSION@@; opens offline, no network request.</p>
@@SECTIONS@@
<script>window.onerror=function(m){document.body.dataset.status='error: '+m;};</script>
<script>@@THREE@@</script>
<script>
const VIEWS=@@DATA@@;
function decode(b64,type){
  const s=atob(b64);const u=new Uint8Array(s.length);
  for(let i=0;i<s.length;i++)u[i]=s.charCodeAt(i);
  return new type(u.buffer);
}
let rendered=0;
for(const v of VIEWS){
  const el=document.getElementById(v.id);const p=v.positions;
  const q=decode(p.data,Uint16Array);const n=p.n;const frame=new Float32Array(n*3);
  function setFrame(f){for(let i=0;i<n*3;i++){const d=i%3;frame[i]=p.lo[d]+q[f*n*3+i]/65535*p.span[d];}}
  setFrame(0);
  const geo=new THREE.BufferGeometry();geo.setAttribute('position',new THREE.BufferAttribute(frame,3));
  geo.setAttribute('color',new THREE.BufferAttribute(decode(v.colours,Float32Array),3));
  const size=Math.max(p.span[0],p.span[1],p.span[2]);
  const mat=new THREE.PointsMaterial({size:size/40,vertexColors:true});
  const scene=new THREE.Scene();scene.background=new THREE.Color(0xfafafa);scene.add(new THREE.Points(geo,mat));
  const c=[p.lo[0]+p.span[0]/2,p.lo[1]+p.span[1]/2,p.lo[2]+p.span[2]/2];
  const camera=new THREE.PerspectiveCamera(40,el.clientWidth/el.clientHeight,size/100,size*100);
  camera.position.set(c[0]+size*1.5,c[1]+size*1.1,c[2]+size*2.0);
  const renderer=new THREE.WebGLRenderer({antialias:true,preserveDrawingBuffer:true});
  renderer.setSize(el.clientWidth,el.clientHeight);el.appendChild(renderer.domElement);
  const controls=new THREE.TrackballControls(camera,renderer.domElement);controls.target.set(c[0],c[1],c[2]);
  function render(){renderer.render(scene,camera);}
  controls.addEventListener('change',render);
  (function loop(){requestAnimationFrame(loop);controls.update();})();
  if(v.playback){
    const slider=document.getElementById(v.id+'-slider'),label=document.getElementById(v.id+'-frame');
    const show=f=>{setFrame(f);geo.attributes.position.needsUpdate=true;label.textContent=f;slider.value=f;render();};
    slider.addEventListener('input',()=>show(+slider.value));
    let timer=null;document.getElementById(v.id+'-play').addEventListener('click',()=>{
      if(timer){clearInterval(timer);timer=null;return;}
      timer=setInterval(()=>show((+slider.value+1)%p.frames),60);});
  }
  render();rendered++;
}
if(document.body.dataset.status==='loading'){
  document.body.dataset.status=rendered===VIEWS.length?'ready':'error: not every view rendered';
}
</script></body></html>
"""
