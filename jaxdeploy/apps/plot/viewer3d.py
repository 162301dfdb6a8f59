"""A 3D viewer of a gridshell in the browser: one self-contained HTML file (no network needed to
open it) showing the deployed rods over the target surface, the joints coloured by their distance
to the target (mm), and, when several shapes are given (a deployment path, a design history), a
slider over them (``docs/theory/gridshells.md#the-3d-viewer``).

Written with plotly's offline HTML and its bundled JavaScript (``include_plotlyjs=True``): WebGL
rendering, orbit/zoom, hover values and animation frames with a slider come with the library, at
the cost of about 4.7 MB per file (the plotly.js bundle; the data itself is a few kB). The
alternative, three.js from the npm registry (about 0.7 MB), would need a hand-written viewer
(camera controls, colour bar, slider) to maintain; one self-contained file per result that opens
anywhere weighed more than its size.
"""

from __future__ import annotations

import numpy as np

__all__ = ["surface_mesh", "viewer_html", "write_viewer"]


def surface_mesh(surface, net, resolution: int = 48):
    """``(vertices (m, 3), triangles (t, 3))`` of the target surface over the net's parameter
    box, cells kept where their four corners lie inside the domain."""
    import jax.numpy as jnp

    from jaxdeploy.rods.gridshell.nets import levels, points

    uv = np.concatenate([net.uv, net.attach_uv])
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    pad = 0.02 * (hi - lo)
    u = np.linspace(lo[0] - pad[0], hi[0] + pad[0], resolution)
    v = np.linspace(lo[1] - pad[1], hi[1] + pad[1], resolution)
    U, W = np.meshgrid(u, v, indexing="ij")
    G = np.stack([U.ravel(), W.ravel()], axis=1)
    X = np.asarray(points(surface, jnp.asarray(G)))
    inside = (np.asarray(levels(surface, jnp.asarray(G))) <= 0).reshape(resolution, resolution)
    idx = np.arange(resolution * resolution).reshape(resolution, resolution)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    keep = inside[:-1, :-1] & inside[1:, :-1] & inside[1:, 1:] & inside[:-1, 1:]
    tri = np.concatenate([np.stack([a[keep], b[keep], c[keep]], 1), np.stack([a[keep], c[keep], d[keep]], 1)])
    return X, tri


def _rod_lines(shell, X):
    from jaxdeploy.rods.gridshell.cutlist import rod_node_ranges

    xs, ys, zs = [], [], []
    for a, b in rod_node_ranges(shell):
        xs += X[a:b + 1, 0].tolist() + [None]
        ys += X[a:b + 1, 1].tolist() + [None]
        zs += X[a:b + 1, 2].tolist() + [None]
    return xs, ys, zs


def _joint_distances(surface, net, shell, X):
    import jax.numpy as jnp

    from jaxdeploy.rods.gridshell import distance_to_surface

    J = X[[a for a, _ in shell.joint_nodes]]
    d, _ = distance_to_surface(surface, jnp.asarray(J), jnp.asarray(net.uv))
    return J, 1e3 * np.asarray(d)


def viewer_html(surface, net, shell, frames, labels=None, title="gridshell") -> str:
    """The viewer's HTML text (module docstring). ``frames``: one shape or a list of shapes, each
    an equilibrium (``.nodes``) or the shell's node positions (n_nodes, 3) in m; ``labels``: one
    per frame (default ``0, 1, ...``)."""
    import plotly.graph_objects as go

    if not isinstance(frames, (list, tuple)):
        frames = [frames]
    shapes = [np.asarray(getattr(f, "nodes", f), float) for f in frames]
    if not shapes:
        raise ValueError("frames must hold at least one shape")
    for k, X in enumerate(shapes):
        if X.shape != (shell.model.n_nodes, 3) or not np.all(np.isfinite(X)):
            raise ValueError(f"frames[{k}] must be the shell's {shell.model.n_nodes} node positions (n, 3), got {X.shape}")
    labels = [str(k) for k in range(len(shapes))] if labels is None else [str(s) for s in labels]
    if len(labels) != len(shapes):
        raise ValueError(f"labels must have one entry per frame ({len(shapes)}), got {len(labels)}")
    V, T = surface_mesh(surface, net)
    dist = [_joint_distances(surface, net, shell, X) for X in shapes]
    dmax = max(float(d.max()) for _, d in dist) or 1.0

    def traces(X, J, d):
        xs, ys, zs = _rod_lines(shell, X)
        return [go.Scatter3d(x=xs, y=ys, z=zs, mode="lines", line=dict(color="#1f4e79", width=5), name="rods",
                             hoverinfo="skip"),
                go.Scatter3d(x=J[:, 0], y=J[:, 1], z=J[:, 2], mode="markers", name="joints",
                             marker=dict(size=4, color=d, cmin=0.0, cmax=dmax, colorscale="Viridis",
                                         colorbar=dict(title="distance to target (mm)")),
                             text=[f"joint {k}: {v:.3g} mm" for k, v in enumerate(d)], hoverinfo="text")]

    target = go.Mesh3d(x=V[:, 0], y=V[:, 1], z=V[:, 2], i=T[:, 0], j=T[:, 1], k=T[:, 2], color="lightgrey",
                       opacity=0.35, name="target", hoverinfo="skip")
    fig = go.Figure(data=[target, *traces(shapes[0], *dist[0])])
    fig.update_layout(title=title, scene=dict(aspectmode="data", xaxis_title="x (m)", yaxis_title="y (m)",
                                              zaxis_title="z (m)"), margin=dict(l=0, r=0, t=40, b=0))
    if len(shapes) > 1:
        fig.frames = [go.Frame(data=traces(X, *dk), traces=[1, 2], name=lab) for X, dk, lab in zip(shapes, dist, labels)]
        fig.update_layout(sliders=[dict(active=0, currentvalue=dict(prefix="frame: "), steps=[
            dict(method="animate", label=lab, args=[[lab], dict(mode="immediate", frame=dict(duration=0, redraw=True),
                                                                transition=dict(duration=0))]) for lab in labels])])
    return fig.to_html(include_plotlyjs=True, full_html=True, div_id="gridshell-viewer", auto_play=False)


def write_viewer(path, surface, net, shell, frames, labels=None, title="gridshell"):
    """Write :func:`viewer_html` to ``path`` atomically; returns the path."""
    from jaxdeploy.jsonio import write_atomic

    return write_atomic(path, viewer_html(surface, net, shell, frames, labels, title))
