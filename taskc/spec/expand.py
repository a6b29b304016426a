"""Expansions of a spec before it is checked: what HPP writes once and taskc needs spelled out.

* :func:`import_object_srdfs`: an object's ``srdf`` adds its handles and contact surfaces
  (:mod:`taskc.spec.srdf`), the ones the spec writes under the same name winning;
* :func:`split_multi_polygon_surfaces`: a contact surface of several ``polygons`` becomes
  one surface per polygon, ``<name>_<k>``.

Both run first in :func:`taskc.spec.crosscheck.crosscheck`, so every later check (unique
names, polygons, placements) and every later stage sees plain handles and surfaces. Items
they add go after the written ones, so the positions of written items stay valid.
"""

from __future__ import annotations

from pathlib import Path

from taskc.errors import ResolveError
from taskc.spec.models import ContactSurface, Spec
from taskc.spec.polygons import polygon_problem
from taskc.spec.report import Report, resolve_reported
from taskc.spec.resolve import resolve_path
from taskc.spec.srdf import SrdfError, read_object_srdf
from taskc.spec.suggest import did_you_mean
from taskc.spec.urdf_info import UrdfInfo, UrdfParseError, read_urdf
from taskc.spec.yamlsource import DocPath


def split_multi_polygon_surfaces(spec: Spec, report: Report) -> None:
    """A surface of several ``polygons`` becomes one surface per polygon, ``<name>_<k>``.

    Each polygon is checked here, at its own position; the first valid one takes the
    surface's place in its list and the others go at the end (positions of the surfaces
    written after it stay valid).
    """
    owners = [(("objects", i, "contact_surfaces"), o) for i, o in enumerate(spec.objects)]
    owners.append((("environment", "contact_surfaces"), spec.environment))
    for base, owner in owners:
        kept, appended = [], []
        for j, surface in enumerate(owner.contact_surfaces):
            if surface.polygons is None:
                kept.append(surface)
                continue
            parts = []
            if len(surface.name) > 61:
                report.error(base + (j, "name"), f"`{surface.name}` is too long for a surface of several "
                             "polygons (`<name>_<k>` must fit in 64 characters)", "shorten the name")
                continue
            for k, polygon in enumerate(surface.polygons):
                problem = polygon_problem(polygon)
                if problem is not None:
                    report.error(base + (j, "polygons", k), *problem)
                    continue
                parts.append(ContactSurface(name=f"{surface.name}_{k}", polygon=polygon))
            kept.extend(parts[:1])
            appended.extend(parts[1:])
        owner.contact_surfaces = kept + appended


def import_object_srdfs(spec: Spec, base_dir: Path, report: Report) -> None:
    """Append each object's SRDF handles and contacts (:mod:`taskc.spec.srdf`) to the spec's own.

    A handle or surface the spec writes under the same name replaces the SRDF's (to change
    a mask, say); the imported ones come after the written ones, so positions stay valid.
    """
    for i, obj in enumerate(spec.objects):
        if obj.srdf is None:
            continue
        where = ("objects", i, "srdf")
        srdf_path = resolve_reported(obj.srdf, base_dir, obj.package_dirs, "SRDF", where, report)
        try:
            urdf_path = resolve_path(obj.urdf, base_dir, obj.package_dirs, what="URDF")
            root_link = _root_link(read_urdf(urdf_path))
        except (ResolveError, UrdfParseError):
            continue  # check_geometry_files reports the URDF
        if srdf_path is None:
            continue
        try:
            handles, contacts = read_object_srdf(srdf_path, root_link)
        except SrdfError as error:
            report.error(where, str(error), "fix the SRDF, or write the handles and contact surfaces in the spec")
            continue
        handles = _select(handles, [h.name for h in handles], obj.srdf_handles, ("objects", i, "srdf_handles"),
                          "handle", report)
        contacts = _select([s for _, s in contacts], [n for n, _ in contacts], obj.srdf_contacts,
                           ("objects", i, "srdf_contacts"), "contact", report)
        written = {h.name for h in obj.handles}
        obj.handles = obj.handles + [h for h in handles if h.name not in written]
        written = {s.name for s in obj.contact_surfaces}
        obj.contact_surfaces = obj.contact_surfaces + [s for s in contacts if s.name not in written]
        if not handles and not contacts:
            report.warning(where, f"{srdf_path.name} has no <handle> or <contact> for object `{obj.name}`")


def _select(items: list, names: list[str], wanted: list[str] | None, path: DocPath, what: str,
            report: Report) -> list:
    """The ``items`` whose SRDF name is in ``wanted`` (all when None); a name not in the SRDF is an error."""
    if wanted is None:
        return items
    for k, name in enumerate(wanted):
        if name not in names:
            known = sorted(set(names))
            report.error(path + (k,), f"the SRDF has no {what} `{name}`",
                         did_you_mean(name, known) or f"{what}s: {', '.join(known) or 'none'}")
    return [item for item, name in zip(items, names, strict=True) if name in wanted]


def _root_link(info: UrdfInfo) -> str:
    """The URDF's root link: the one link that is no joint's child."""
    children = {joint.child for joint in info.joints.values()}
    roots = sorted(link for link in info.links if link not in children)
    return roots[0] if roots else ""
