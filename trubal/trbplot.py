"""Output of the Plot command: one page per command, appended to TRB.PS (PostScript written
here by hand: it is a small text format), and optionally the same picture as PNG or SVG via
matplotlib.

What is drawn is the x-y plane.  In 2-D mode that is the whole assembly; in 3-D it is the slice
through z = Lz/2: disks are the circles in which that plane cuts the spheres, and vectors and
forces are drawn for the spheres it cuts (projected onto x-y).

Items: Bound (the cell outline), Disks (shaded circles), Forces (a line between the centres of
each loaded contact, its width proportional to the normal force), Velocity (arrows, the longest
scaled to one largest diameter), Rdisp (the displacement since Plot SAve, scaled the same way),
ROtation (a spoke per disk turned by its z rotation since Plot SAve, from +x counter-clockwise),
Wall (the two wall planes), WCap (the wall spheres as white circles).
"""
from __future__ import annotations

import os

import numpy as np

from .engine.periodic import branch_vector

PS_FILE = "TRB.PS"
PAGE_W, PAGE_H, MARGIN = 612.0, 792.0, 40.0   # US letter, points


def save_state(sim):
    """Plot SAve: what Rdisp and ROtation compare against (kept in memory, as in TRUBAL)."""
    s = sim.scene.spheres
    return {"position": s.position.copy(), "rotation": s.rotation.copy(),
            "cycle": sim.scene.cycle}


def _min_image(d, lengths, shear_step):
    d = d.copy()
    ly = lengths[1]
    up = d[:, 1] > 0.5 * ly
    down = d[:, 1] < -0.5 * ly
    d[up, 1] -= ly
    d[up, 0] -= shear_step
    d[down, 1] += ly
    d[down, 0] += shear_step
    d[:, 0] -= lengths[0] * np.round(d[:, 0] / lengths[0])
    d[:, 2] -= lengths[2] * np.round(d[:, 2] / lengths[2])
    return d


def elements(sim, items, saved=None):
    """The picture as plain shapes: a dict of lists, in the cell's length units."""
    sc = sim.scene
    s, c, cell = sc.spheres, sc.contacts, sc.cell
    L = cell.lengths
    z0 = 0.5 * L[2]
    dz = s.position[:, 2] - z0
    dz -= L[2] * np.round(dz / L[2])
    cut = np.abs(dz) < s.radius if not sim.planar else np.ones(s.count, bool)
    if sim.planar:
        section = s.radius
    else:   # (only where the plane cuts: far from it dz ** 2 may not be representable)
        section = np.zeros(s.count)
        section[cut] = np.sqrt(np.maximum(s.radius[cut] ** 2 - dz[cut] ** 2, 0.0))
    rmax = float(s.radius.max()) if s.count else 1.0
    out = {"rect": [], "circle": [], "line": [], "arrow": [], "notes": []}
    if "Bound" in items:
        out["rect"].append((0.0, 0.0, L[0], L[1]))
    member = sc.walls.member if sc.walls.on else np.zeros(s.count, np.int8)
    if member.shape[0] < s.count:
        member = np.concatenate([member, np.zeros(s.count - member.shape[0], np.int8)])
    if "Disks" in items:
        # shaded; wall spheres too unless WCap draws them white; inactive ones paler
        shown = cut & (member >= 0) if "WCap" not in items else cut & (member == 0)
        for i in np.nonzero(shown)[0]:
            out["circle"].append((s.position[i, 0], s.position[i, 1], section[i], 0.75))
        for i in np.nonzero(cut & (member < 0))[0]:
            out["circle"].append((s.position[i, 0], s.position[i, 1], section[i], 0.92))
    if "WCap" in items:
        for i in np.nonzero(cut & (member > 0))[0]:
            out["circle"].append((s.position[i, 0], s.position[i, 1], section[i], 1.0))
    if "Wall" in items:
        for y in sc.walls.position:
            y = y % L[1]
            out["line"].append((0.0, y, L[0], y, 0.02 * rmax * 4))
    if "Forces" in items and c.readable:
        loaded = np.nonzero(c.normal_force > 0.0)[0]
        if loaded.size:
            fmax = float(c.normal_force[loaded].max())
            for p in loaded:
                i, j = int(c.first[p]), int(c.second[p])
                if not (cut[i] or cut[j]):
                    continue
                d = branch_vector(s.position, i, j, L, cell.shear_step)
                x, y = s.position[i, 0], s.position[i, 1]
                out["line"].append((x, y, x + d[0], y + d[1],
                                    0.5 * rmax * c.normal_force[p] / fmax))
            out["notes"].append(f"largest force {fmax:.3g}")

    def vectors(v, label):
        show = np.nonzero(cut)[0]
        size = np.sqrt(v[show, 0] ** 2 + v[show, 1] ** 2) if show.size else np.zeros(0)
        top = float(size.max()) if size.size else 0.0
        if top <= 0.0:
            out["notes"].append(f"{label}: all zero")
            return
        k = 2.0 * rmax / top
        for i in show:
            out["arrow"].append((s.position[i, 0], s.position[i, 1], k * v[i, 0], k * v[i, 1]))
        out["notes"].append(f"{label}: longest {top:.3g} drawn as {2 * rmax:.3g}")

    if "Velocity" in items:
        vectors(s.velocity, "velocity")
    if saved is not None:
        n = min(saved["position"].shape[0], s.count)
        if "Rdisp" in items:
            d = np.zeros((s.count, 3))
            d[:n] = _min_image(s.position[:n] - saved["position"][:n], L, cell.shear_step)
            vectors(d, f"displacement since cycle {saved['cycle']}")
        if "ROtation" in items:
            turn = np.zeros(s.count)
            turn[:n] = s.rotation[:n, 2] - saved["rotation"][:n, 2]
            for i in np.nonzero(cut)[0]:
                r = section[i]
                out["line"].append((s.position[i, 0], s.position[i, 1],
                                    s.position[i, 0] + r * np.cos(turn[i]),
                                    s.position[i, 1] + r * np.sin(turn[i]), 0.1 * rmax))
            out["notes"].append(f"rotation since cycle {saved['cycle']}: largest "
                                f"{float(np.abs(turn).max()) if turn.size else 0.0:.3g} rad")
    return out


def _ps_page(sim, items, shapes, page):
    L = sim.scene.cell.lengths
    scale = min((PAGE_W - 2 * MARGIN) / L[0], (PAGE_H - 3 * MARGIN) / L[1])
    ox, oy = MARGIN, MARGIN
    title = (f"trubal plot {page}: {' '.join(items)}  cycle {sim.scene.cycle}  "
             f"{'2-D' if sim.planar else 'slice z = %.4g' % (0.5 * L[2])}")
    t = [f"%%Page: {page} {page}", "gsave",
         f"{ox:.2f} {oy:.2f} translate {scale:.6g} {scale:.6g} scale",
         f"{1.0 / scale:.6g} setlinewidth"]
    t.append(f"newpath 0 0 moveto {L[0]:.6g} 0 lineto {L[0]:.6g} {L[1]:.6g} lineto "
             f"0 {L[1]:.6g} lineto closepath clip")
    for x, y, r, gray in shapes["circle"]:
        t.append(f"newpath {x:.6g} {y:.6g} {r:.6g} 0 360 arc gsave {gray:.3g} setgray fill "
                 f"grestore 0 setgray stroke")
    for x1, y1, x2, y2, w in shapes["line"]:
        t.append(f"gsave {max(w, 1.0 / scale):.6g} setlinewidth newpath {x1:.6g} {y1:.6g} moveto "
                 f"{x2:.6g} {y2:.6g} lineto stroke grestore")
    for x, y, dx, dy in shapes["arrow"]:
        n = np.hypot(dx, dy)
        if n == 0.0:
            continue
        h = 0.25 * n
        ux, uy = dx / n, dy / n
        ex, ey = x + dx, y + dy
        t.append(f"newpath {x:.6g} {y:.6g} moveto {ex:.6g} {ey:.6g} lineto stroke newpath "
                 f"{ex:.6g} {ey:.6g} moveto {ex - h * ux + 0.4 * h * uy:.6g} "
                 f"{ey - h * uy - 0.4 * h * ux:.6g} lineto {ex - h * ux - 0.4 * h * uy:.6g} "
                 f"{ey - h * uy + 0.4 * h * ux:.6g} lineto closepath fill")
    t.append("initclip")
    for x, y, w, h in shapes["rect"]:
        t.append(f"gsave {2.0 / scale:.6g} setlinewidth newpath {x:.6g} {y:.6g} moveto "
                 f"{w:.6g} 0 rlineto 0 {h:.6g} rlineto {-w:.6g} 0 rlineto closepath stroke "
                 f"grestore")
    t.append("grestore")
    lines = [title] + shapes["notes"]
    for k, text in enumerate(lines):
        safe = text.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)")
        t.append(f"/Helvetica findfont 10 scalefont setfont {MARGIN:.1f} "
                 f"{PAGE_H - MARGIN - 12 * k:.1f} moveto ({safe}) show")
    t.append("showpage")
    return "\n".join(t) + "\n"


def _picture(sim, items, shapes, path):
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.patches import Circle, Rectangle
    L = sim.scene.cell.lengths
    fig, ax = plt.subplots(figsize=(6, 6 * L[1] / L[0]))
    for x, y, r, gray in shapes["circle"]:
        ax.add_patch(Circle((x, y), r, facecolor=str(gray), edgecolor="black", lw=0.5))
    for x1, y1, x2, y2, w in shapes["line"]:
        ax.plot([x1, x2], [y1, y2], color="black", lw=max(0.3, 72 * 6 / L[0] * w))
    for x, y, dx, dy in shapes["arrow"]:
        ax.annotate("", (x + dx, y + dy), (x, y), arrowprops={"arrowstyle": "->", "lw": 0.6})
    for x, y, w, h in shapes["rect"]:
        ax.add_patch(Rectangle((x, y), w, h, fill=False, lw=1.2))
    ax.set_xlim(0, L[0])
    ax.set_ylim(0, L[1])
    ax.set_aspect("equal")
    ax.set_title(f"{' '.join(items)}  cycle {sim.scene.cycle}", fontsize=9)
    if shapes["notes"]:
        ax.set_xlabel("; ".join(shapes["notes"]), fontsize=7)
    fig.savefig(path)
    plt.close(fig)


HEADER = ("%!PS-Adobe-3.0\n%%Creator: trubal Plot\n%%BoundingBox: 0 0 612 792\n"
          "%%DocumentNeededResources: font Helvetica\n%%Pages: (atend)\n%%EndComments\n"
          "%%BeginProlog\n%%EndProlog\n")
TRAILER = "%%Trailer\n%%Pages: {pages}\n%%EOF\n"


def _pages_and_end(fh):
    """(pages in TRB.PS, offset where the next page goes: the start of its trailer)."""
    size = fh.seek(0, os.SEEK_END)
    fh.seek(max(0, size - 64))
    tail = fh.read(min(size, 64))
    at = tail.rfind(b"%%Trailer\n")
    if at >= 0:
        try:
            pages = int(tail[at:].split(b"\n")[1].split(b":")[1])
            return pages, size - len(tail) + at
        except (IndexError, ValueError):
            pass
    # no trailer (a file of an older trubal, or a run stopped in the middle of a page): count
    fh.seek(0)
    text = fh.read(size)
    return text.count(b"\n%%Page: "), size


def _next_picture(workdir, page):
    """The number of the next TRB-NNNN picture: the page's, or past every existing picture."""
    top = 0
    for name in os.listdir(workdir or "."):
        stem, dot, ext = name.rpartition(".")
        if stem.startswith("TRB-") and stem[4:].isdigit() and ext.lower() in ("png", "svg"):
            top = max(top, int(stem[4:]))
    return max(page, top + 1)


def plot(sim, items, saved, workdir, extra=()):
    """Append one page to TRB.PS (after the pages already there, its trailer rewritten), and
    write TRB-<number>.png/.svg (never over an earlier one); returns (page, files written)."""
    shapes = elements(sim, items, saved)
    path = os.path.join(workdir, PS_FILE)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    with os.fdopen(fd, "r+b") as fh:
        try:
            import fcntl
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)   # (another run's page is written whole)
        except (ImportError, OSError):   # pragma: no cover
            pass
        pages, end = _pages_and_end(fh)
        page = pages + 1
        text = (HEADER if end == 0 else "") + _ps_page(sim, items, shapes, page) \
            + TRAILER.format(pages=page)
        if fh.seek(0, os.SEEK_END) > end:   # (the old trailer goes)
            fh.seek(end)
            fh.truncate()
        fh.write(text.encode("latin-1", "replace"))
        fh.flush()
        files = [PS_FILE]
        number = _next_picture(workdir, page) if extra else page
        for kind in extra:
            name = f"TRB-{number:04d}.{kind}"
            picture = os.path.join(workdir, name)
            try:
                _picture(sim, items, shapes, picture)
            except OSError as e:   # (the error need not name the file)
                raise OSError(e.errno, e.strerror or str(e), picture) from None
            files.append(name)
    return page, files
