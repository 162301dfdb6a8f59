"""Run the sections of the registry with a progress bar, time them and write the report."""

from __future__ import annotations

import pathlib
import platform
import time
import traceback

from jaxdeploy.apps.reproduce import registry
from jaxdeploy.apps.reproduce._common import Context, Row, SectionOutput

__all__ = ["environment", "reproduce"]


def environment() -> dict:
    """Versions (python, jax, numpy, scipy, matplotlib, equinox, optimistix), precision and device."""
    import importlib

    import jax

    env = {"python": platform.python_version(), "platform": platform.platform()}
    for mod in ("jax", "jaxlib", "numpy", "scipy", "matplotlib", "equinox", "optimistix", "lineax", "diffrax"):
        try:
            env[mod] = importlib.import_module(mod).__version__
        except Exception:  # pragma: no cover - optional
            env[mod] = "not installed"
    env["precision"] = "float64 (jax_enable_x64)" if jax.config.jax_enable_x64 else "float32"
    env["device"] = ", ".join(f"{d.platform}:{d.device_kind}" for d in jax.devices())
    return env


def reproduce(out, *, quick: bool = False, only=None, progress: bool | None = None) -> dict:
    """Run the sections (all, or those named in ``only``) into folder ``out``; write
    ``out/report.md`` and ``out/report.html``; return the report as a dict with ``sections``
    (per section: key, title, panels, seconds, files, rows, missing, error), ``rows`` (every
    validation row), ``environment``, ``quick``, ``seconds`` and ``files``.

    A section that raises is reported as failed (its traceback in the report), never silently
    skipped; missing panels are listed with their reason. ``progress``: a tqdm bar over the
    sections (default: only on a terminal).
    """
    from tqdm.auto import tqdm

    from jaxdeploy.apps.reproduce import report as _report

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    chosen = registry.select(only)
    # the missing panels are always listed, whatever --only selects
    sections = tuple(s for s in registry.SECTIONS if s in chosen or not s.available)
    ctx = Context(out, quick=bool(quick))
    t_start = time.perf_counter()
    done = []
    disable = {True: False, False: True, None: None}[None if progress is None else bool(progress)]
    bar = tqdm(sections, desc="reproduce", unit="section", disable=disable)
    for sec in bar:
        bar.set_postfix_str(sec.key)
        skipped = sec.quick_skip if (quick and sec.available and sec.quick_skip) else None
        entry = dict(key=sec.key, title=sec.title, panels=sec.panels, seconds=0.0, files=[], rows=[], figures=[],
                     text="", missing=sec.missing or skipped, error=None)
        if sec.available and not skipped:
            t0 = time.perf_counter()
            try:
                res: SectionOutput = sec.build(ctx)
                entry.update(files=res.files, rows=res.rows, figures=res.figures, text=res.text)
            except Exception as err:  # report it, with its traceback: never a silent gap
                entry["error"] = f"{type(err).__name__}: {err}\n{traceback.format_exc()}"
                entry["rows"] = [Row(f"section {sec.key} runs", sec.panels, f"{type(err).__name__}: {err}", "no error",
                                     "fail")]
            entry["seconds"] = time.perf_counter() - t0
        done.append(entry)
    rep = dict(sections=done, rows=[r for e in done for r in e["rows"]], environment=environment(), quick=bool(quick),
               seconds=time.perf_counter() - t_start, out=str(out))
    rep["files"] = _report.write(rep, out)
    return rep
