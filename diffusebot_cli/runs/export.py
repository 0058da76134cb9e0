"""What ``diffusebot export`` does, callable without the CLI: a robot or design -> fabrication files.

Everything is computed first and written last (each file atomically), so a refused input leaves
no file behind. Beside the main mesh ``OUT`` a manifest ``OUT.export.json`` records the source,
the workspace -> mm transform and every written file's checks (and the lattice's relative
density, which ``diffusebot inspect`` shows).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from diffusebot_cli import console
from diffusebot_cli.artifacts import all_or_none, atomic_path, sha256_file
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.export.controller import controller_table, write_controller
from diffusebot_cli.export.mesh import ExportFrame, load_solid, mesh_report, surface_of, write_mesh
from diffusebot_cli.recipes import recipe_from_dict

MANIFEST_SUFFIX = ".export.json"


@dataclass
class ExportOptions:
    """The flags of ``diffusebot export``."""

    meshes: list[Path] = field(default_factory=list)  # --stl/--obj/--ply outputs
    size_mm: float = 80.0
    scale: float | None = None  # mm per workspace unit; overrides size_mm
    assembly: bool = False
    actuators: Path | None = None
    controller: Path | None = None
    rollout: Path | None = None
    lattice: bool = False
    spacing_mm: float = 2.5
    beam_mm: float = 0.4
    shell_mm: float = 1.0
    from_particles: bool = False
    png: Path | None = None  # cut-away picture of the printed part
    seed: int = 0


def manifest_path(mesh_path: str | os.PathLike) -> Path:
    """The manifest written beside an exported mesh: ``finger.stl`` -> ``finger.export.json``."""
    mesh_path = Path(mesh_path)
    return mesh_path.with_name(mesh_path.stem + MANIFEST_SUFFIX)


def _sibling(path: Path, tag: str) -> Path:
    return path.with_name(f"{path.stem}_{tag}{path.suffix}")


def _write_json(path: Path, doc: dict) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
    return path


def export_design(design: str | os.PathLike, opts: ExportOptions) -> list[tuple[Path, str]]:
    """Export a robot or design artifact for fabrication.

    Returns
    -------
    (path, one-line description) of every file written.
    """
    design = Path(design)
    for mesh_out in opts.meshes:
        if mesh_out.suffix.lower() not in (".stl", ".obj", ".ply"):
            raise DiffusebotError(f"{mesh_out}: unknown mesh format '{mesh_out.suffix}' (expected .stl, .obj or .ply)")
    if opts.controller is not None and opts.controller.suffix.lower() not in (".csv", ".json"):
        raise DiffusebotError(f"{opts.controller}: `controller` must end in .csv or .json")
    if not (opts.meshes or opts.actuators or opts.controller or opts.png):
        raise DiffusebotError("export: nothing to write; give `stl`/`obj`/`ply` OUT, `actuators` DIR, `controller` FILE or `png`")
    if (opts.assembly or opts.lattice) and not opts.meshes:
        raise DiffusebotError("export: `assembly` and `lattice` shape the mesh output; give `stl`/`obj`/`ply` OUT too")
    if opts.rollout is not None and opts.controller is None:
        raise DiffusebotError("export: `rollout` is the source of `controller`; give `controller` FILE too")
    if opts.png is not None and opts.png.suffix.lower() != ".png":
        raise DiffusebotError(f"{opts.png}: `png` must end in .png")
    solid = load_solid(design)
    console.step(f"meshing {design}")
    surface = surface_of(solid, from_particles=opts.from_particles)
    frame = ExportFrame.fit(surface, opts.size_mm, opts.scale)
    part = frame.mesh(surface)
    positions, actuator = solid.data["positions"], solid.data["actuator"]

    pending: list[tuple[Path, str, Callable[[Path], object]]] = []  # (path, description, writer)
    manifest: dict[str, object] = {
        "source": str(design),
        "source_sha256": sha256_file(design),
        "kind": solid.kind,
        "task": solid.attrs.get("task", solid.config.get("task", "")),
        "mesh_source": "solid particles" if opts.from_particles or "mesh/vertices" not in solid.data
        else "mesh/vertices, mesh/faces",
        "units": "mm",
        "frame": "z up (workspace y), x = workspace x, y = -workspace z; main part's bounding box from the origin",
        "workspace_to_mm": np.round(frame.matrix, 9).tolist(),
        "size_mm": round(float(np.ptp(part.vertices, axis=0).max()), 4),
        "mm_per_unit": frame.scale,
        "solid": mesh_report(part),
        "files": {},
    }
    printed = part
    if opts.lattice:
        from diffusebot_cli.export.lattice import voronoi_lattice

        console.step(f"Voronoi lattice: spacing {opts.spacing_mm:g} mm, beams {opts.beam_mm:g} mm, shell {opts.shell_mm:g} mm")
        with console.progress("lattice", None) as bar:
            lattice = voronoi_lattice(part, opts.spacing_mm, opts.beam_mm, opts.shell_mm, seed=opts.seed, progress=bar)
        printed = lattice.mesh
        manifest["lattice"] = lattice.record()
    for mesh_out in opts.meshes:
        info = {"role": "part", **mesh_report(printed)}
        if opts.lattice:
            info["lattice"] = manifest["lattice"]
        manifest["files"][mesh_out.name] = info
        what = f"{info['triangles']} triangles, {info['volume_mm3']:.0f} mm^3"
        if opts.lattice:
            what += f", lattice relative density {manifest['lattice']['relative_density']:.3f}"
        pending.append((mesh_out, what, partial(write_mesh, mesh=printed)))
    if opts.png is not None:
        from diffusebot_cli.export.render import cutaway_png

        pending.append((opts.png, "cut-away picture of the printed part", partial(cutaway_png, printed)))
    if opts.assembly:
        from diffusebot_cli.export.assembly import gripper_assembly

        parts = gripper_assembly(surface, positions, recipe_from_dict(solid.config))
        for tag, mesh in (("mirror", frame.mesh(parts.mirror)), ("base", frame.mesh(parts.base))):
            for mesh_out in opts.meshes:
                out = _sibling(mesh_out, tag)
                manifest["files"][out.name] = {"role": tag, **mesh_report(mesh)}
                pending.append((out, f"{tag}: {len(mesh.faces)} triangles", partial(write_mesh, mesh=mesh)))
        manifest["mirror_plane_x_mm"] = round(float(frame.points([[parts.mirror_plane_x, 0, 0]])[0, 0]), 4)

    if opts.actuators is not None:
        from diffusebot_cli.export.regions import coloured_surface, split_regions

        console.step("meshing actuator regions")
        regions = split_regions(surface, positions, actuator, solid.data["fibre"], frame)
        records = []
        for region in regions:
            out = opts.actuators / f"{region.name}.stl"
            what = f"{region.name}: {region.particles} particles, {region.mesh.volume:.0f} mm^3"
            pending.append((out, what, partial(write_mesh, mesh=region.mesh)))
            records.append(region.record(out.name))
        colour = coloured_surface(part, frame.points(positions), actuator)
        pending.append((opts.actuators / "regions.ply", "surface coloured by actuator region", partial(write_mesh, mesh=colour)))
        total = sum(float(r.mesh.volume) for r in regions)
        region_doc = {
            "source": str(design),
            "units": "mm",
            "workspace_to_mm": manifest["workspace_to_mm"],
            "solid_volume_mm3": manifest["solid"]["volume_mm3"],
            "regions_volume_mm3": round(total, 3),
            "regions": records,
        }
        what = f"{len(regions)} regions: fibre direction, centroid, tendon span"
        pending.append((opts.actuators / "regions.json", what, partial(_write_json, doc=region_doc)))

    if opts.controller is not None:
        table = controller_table(solid, opts.rollout)
        what = f"{table.frames} frames x {table.actuation.shape[1]} actuators, dt {table.frame_dt_s:.4g} s ({table.source})"
        pending.append((opts.controller, what, partial(write_controller, table=table)))
    if opts.meshes:
        pending.append((manifest_path(opts.meshes[0]), "export manifest", partial(_write_json, doc=manifest)))

    with all_or_none() as stage:  # every file of the export, or none when one fails
        for path, _, write in pending:
            write(stage(path))
    return [(path, what) for path, what, _ in pending]
