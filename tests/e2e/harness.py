"""Browser end-to-end harness: a real JupyterLab, driven in headless Chromium by Playwright.

What one lab test does (``run_notebook`` then ``exercise_main_widget``):

1. serve a cleaned temporary copy of the notebook (outputs stripped) from a private
   ``jupyter lab`` server (``LabServer``: free port, random token, isolated ``JUPYTER_*`` dirs);
2. open it with ``?reset``, wait for the status bar's ``| Idle``, click Run > Run All Cells;
3. wait until every non-empty code cell has an execution count (or an error stopped the run),
   no prompt shows ``[*]`` and the kernel is idle; fail with the failing cell's source and
   traceback when any output is an ``error`` (read from JupyterLab's output models, including
   those of ipywidgets ``Output`` widgets, since in the DOM an error looks like a warning on
   stderr; warnings are only reported);
4. find the lab's main widget (``.labkit-main-widget``), scroll it into view, screenshot, move its
   first slider with the keyboard (or click its toggle/checkbox), wait until the figure's PNG
   ``src`` changes and the kernel is idle again, check for errors again, screenshot, and
   finally check JupyterLab's log console for exceptions raised in widget callbacks outside
   any ``Output`` widget.

Selectors and pitfalls come from ``docs/browser-e2e.md`` (JupyterLab 4.6, ipywidgets 8.1).
This module imports Playwright lazily, so it can be imported (and collected by
``--doctest-modules``) where Playwright is not installed.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

MAIN_WIDGET_CLASS = "labkit-main-widget"  # == labkit.widgets.MAIN_WIDGET_CLASS (checked by a test)
CHROMIUM = os.environ.get("LABKIT_E2E_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]
VIEWPORT = {"width": 1280, "height": 1100}
REQUIRED_ENV = "LABKIT_E2E_REQUIRED"

NOTEBOOK = ".jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook"
KERNEL_STATUS = "span[title^='Change kernel']"  # status bar: "Python 3 (ipykernel) | Idle"
RUN_ALL = "li[data-command='runmenu:run-all']"
_IDLE = re.compile(r"\|\s*Idle$")
_MASTER_NAME = re.compile(r"^\d\d_.+\.(ipynb|py)$")
# Evidence in a master notebook's code that it shows a labkit main widget.
_WIDGET_EVIDENCE = (
    MAIN_WIDGET_CLASS,
    "MAIN_WIDGET_CLASS",
    "labkit.widgets",
    "from labkit import widgets",
)


# --------------------------------------------------------------------------- discovery
def requirements_problem() -> str | None:
    """Say why the browser tests cannot run here, or return None when they can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError as exc:
        return (
            f"playwright is not importable ({exc}); run `bash .ci/e2e-setup.sh VENV` "
            "(installs Debian chromium and the `e2e` extra)"
        )
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        return (
            f"no Chromium at {CHROMIUM}; run `bash .ci/e2e-setup.sh VENV` "
            "(apt-get install chromium) or set LABKIT_E2E_CHROMIUM"
        )
    try:
        import jupyterlab  # noqa: F401
    except ImportError as exc:
        return f"jupyterlab is not importable ({exc})"
    return None


def load_notebook(path: Path) -> dict:
    """A notebook as a JSON dict: an ``.ipynb`` file or a jupytext percent master (``.py``)."""
    if path.suffix == ".py":
        import jupytext
        import nbformat

        nb = jupytext.read(path, fmt="py:percent")
        nb.metadata.pop("jupytext", None)
        return json.loads(nbformat.writes(nb))
    return json.loads(path.read_text(encoding="utf-8"))


def master_notebooks(source_dir: Path) -> list[Path]:
    """All masters ``NN_name.py`` (or ``.ipynb``) in ``source_dir``, sorted by name."""
    if not source_dir.is_dir():
        return []
    return sorted(p for p in source_dir.iterdir() if _MASTER_NAME.match(p.name))


def code_sources(nb_path: Path) -> list[str]:
    """The source of every code cell of a notebook, in order."""
    nb = load_notebook(nb_path)
    out = []
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            src = cell.get("source", "")
            out.append("".join(src) if isinstance(src, list) else src)
    return out


def has_main_widget(nb_path: Path) -> bool:
    """Whether the notebook's code shows a labkit main widget (by class or ``labkit.widgets``)."""
    try:
        code = "\n".join(code_sources(nb_path))
    except (OSError, ValueError):
        return True  # unreadable: let the browser test say what is wrong with it
    return any(word in code for word in _WIDGET_EVIDENCE)


def lab_notebooks(source_dir: Path) -> list[Path]:
    """The master notebooks that the browser test covers: those with a main widget."""
    return [p for p in master_notebooks(source_dir) if has_main_widget(p)]


def copy_clean_notebook(src: Path, dest_dir: Path) -> Path:
    """Copy a notebook into ``dest_dir`` without outputs, execution counts or widget state."""
    nb = load_notebook(src)
    nb.get("metadata", {}).pop("widgets", None)
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
    dest = dest_dir / f"{src.stem}.ipynb"
    dest.write_text(json.dumps(nb, indent=1), encoding="utf-8")
    return dest


# --------------------------------------------------------------------------- the server
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _write_settings(settings_dir: Path) -> None:
    files = {
        # the "Jupyter news?" toast covers the bottom-right corner of every screenshot
        "@jupyterlab/apputils-extension/notification": {
            "fetchNews": "false",
            "checkForUpdates": False,
        },
        # all cells in the DOM (no virtual scrolling), so prompts and outputs can be read
        "@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
        # the copy is thrown away anyway; no "file changed on disk" dialogs
        "@jupyterlab/docmanager-extension/plugin": {"autosave": False},
    }
    for name, value in files.items():
        path = settings_dir / f"{name}.jupyterlab-settings"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(value), encoding="utf-8")


class LabServer:
    """A private ``jupyter lab`` serving ``root`` on 127.0.0.1 (a context manager)."""

    def __init__(self, root: Path, home: Path, *, start_timeout: float = 60.0) -> None:
        self.root = Path(root)
        self.home = Path(home)
        self.start_timeout = start_timeout
        self.token = secrets.token_hex(16)
        self.port = 0
        self.proc: subprocess.Popen[bytes] | None = None
        self.log_path = self.home / "server.log"
        self.start_s: float | None = None

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def env(self) -> dict[str, str]:
        h = self.home
        env = dict(os.environ)
        env.update(
            {
                "JUPYTER_CONFIG_DIR": str(h / "config"),
                "JUPYTER_DATA_DIR": str(h / "data"),
                "JUPYTER_RUNTIME_DIR": str(h / "runtime"),
                "IPYTHONDIR": str(h / "ipython"),
                "JUPYTERLAB_SETTINGS_DIR": str(h / "settings"),
                "JUPYTERLAB_WORKSPACES_DIR": str(h / "workspaces"),
                "JUPYTER_PLATFORM_DIRS": "1",
                "PYDEVD_DISABLE_FILE_VALIDATION": "1",
            }
        )
        # a student's Jupyter has neither: CI's MPLBACKEND=Agg would hide inline figures
        env.pop("JUPYTER_PATH", None)
        env.pop("MPLBACKEND", None)
        return env

    def start(self) -> LabServer:
        _write_settings(self.home / "settings")
        t0 = time.perf_counter()
        last = ""
        for _attempt in range(3):  # a free port can be taken between probing and binding
            self.port = _free_port()
            cmd = [
                sys.executable,
                "-m",
                "jupyterlab",
                "--no-browser",
                "--allow-root",
                f"--port={self.port}",
                "--ServerApp.port_retries=0",
                "--ServerApp.ip=127.0.0.1",
                f"--IdentityProvider.token={self.token}",
                f"--ServerApp.root_dir={self.root}",
                "--LabApp.expose_app_in_browser=True",
            ]
            with open(self.log_path, "wb") as log:
                self.proc = subprocess.Popen(
                    cmd,
                    env=self.env(),
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )
            deadline = time.monotonic() + self.start_timeout
            while time.monotonic() < deadline:
                if self.proc.poll() is not None:
                    break
                try:
                    self.api("GET", "/api/status", timeout=1)
                    self.start_s = round(time.perf_counter() - t0, 2)
                    return self
                except OSError:
                    time.sleep(0.2)
            last = self.log_path.read_text(errors="replace")[-3000:]
            self.stop()
        raise RuntimeError(f"jupyter lab did not start; end of its log:\n{last}")

    def api(self, method: str, path: str, *, timeout: float = 10) -> Any:
        req = urllib.request.Request(
            self.base_url + path, method=method, headers={"Authorization": f"token {self.token}"}
        )
        with urllib.request.urlopen(req, timeout=timeout) as resp:  # noqa: S310 (localhost)
            body = resp.read()
        return json.loads(body) if body else None

    def url(self, rel_path: str) -> str:
        q = urllib.parse.quote(rel_path)
        return f"{self.base_url}/lab/tree/{q}?reset&token={self.token}"

    def shutdown_sessions(self) -> None:
        """End every kernel session (so the next notebook starts with a cold kernel)."""
        try:
            for sess in self.api("GET", "/api/sessions"):
                self.api("DELETE", f"/api/sessions/{sess['id']}")
        except OSError:
            pass

    def stop(self) -> None:
        proc, self.proc = self.proc, None
        if proc is None or proc.poll() is not None:
            return
        proc.send_signal(signal.SIGTERM)  # jupyter_server shuts its kernels down
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)

    def __enter__(self) -> LabServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


# --------------------------------------------------------------------------- the browser
def launch_browser(playwright: Any) -> Any:
    """Launch Debian's Chromium (never a Playwright-downloaded build)."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)


@dataclass
class LabRun:
    """What a browser run measured and saved (for the report)."""

    notebook: str
    timings: dict[str, float] = field(default_factory=dict)
    screenshots: list[Path] = field(default_factory=list)
    stderr: list[str] = field(default_factory=list)
    control: str = ""
    update_latency_s: float | None = None

    def mark(self, name: str, t0: float) -> float:
        now = time.perf_counter()
        self.timings[name] = round(now - t0, 2)
        return now


_STATE_JS = """
([nbSel, path]) => {
  // Outputs are read from JupyterLab's models (window.jupyterapp, exposed by the server option
  // --LabApp.expose_app_in_browser): in the DOM an error and a warning on stderr look the same.
  const app = window.jupyterapp;
  const dom = document.querySelector(nbSel);
  if (!app || !dom) return null;
  const panels = [...app.shell.widgets('main')].filter(
      w => w.context && w.content && w.content.widgets && w.context.path === path);
  const panel = panels.length ? panels[0] : app.shell.currentWidget;
  if (!panel || !panel.content || !panel.content.widgets) return null;
  const prompts = [], errors = [], stderr = [];
  let code = -1;
  panel.content.widgets.forEach((cell, i) => {
    if (cell.model.type !== 'code') return;
    code += 1;
    const p = cell.node.querySelector('.jp-InputArea-prompt');
    prompts.push(p ? p.textContent.trim() : '');
    const errs = [];
    // the cell's output area and every OutputArea nested in it (ipywidgets Output widgets)
    const walk = (w) => {
      if (w.hasClass && w.hasClass('jp-OutputArea') && w.model && w.model.toJSON) {
        for (const o of w.model.toJSON()) {
          if (o.output_type === 'error') {
            errs.push([o.ename + ': ' + o.evalue].concat(o.traceback || []).join('\\n'));
          } else if (o.output_type === 'stream' && o.name === 'stderr') {
            stderr.push(Array.isArray(o.text) ? o.text.join('') : o.text);
          }
        }
      }
      if (w.children) for (const c of w.children()) walk(c);
    };
    walk(cell.outputArea);
    if (errs.length) errors.push({cell: i, code: code, text: errs.join('\\n')});
  });
  return {ncells: panel.content.widgets.length, prompts: prompts, errors: errors,
          stderr: stderr};
}
"""
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


_LOG_ERRORS_JS = """
async ([path]) => {
  // Exceptions in widget callbacks outside an Output widget show only in JupyterLab's log
  // console (ipywidgets logs them at level "error"); open it and read its output model.
  const app = window.jupyterapp;
  if (!app || !app.commands.hasCommand('logconsole:open')) return null;
  await app.commands.execute('logconsole:open', {source: path, activate: false});
  await new Promise(r => setTimeout(r, 300));
  const errs = [];
  const walk = (w) => {
    if (w.hasClass && w.hasClass('jp-OutputArea') && w.model && w.model.toJSON) {
      for (const o of w.model.toJSON()) if (o.output_type === 'error') {
        errs.push([o.ename + ': ' + o.evalue].concat(o.traceback || []).join('\\n'));
      }
    }
    if (w.children) for (const c of w.children()) walk(c);
  };
  for (const area of ['main', 'down']) {
    for (const w of app.shell.widgets(area)) {
      if (w.hasClass('jp-LogConsolePanel') || w.node.querySelector('.jp-LogConsolePanel')) walk(w);
    }
  }
  return errs;
}
"""


def _assert_no_callback_errors(page: Any, name: str) -> None:
    errs = page.evaluate(_LOG_ERRORS_JS, [name])
    if errs:
        tb = _ANSI.sub("", "\n".join(errs)).strip().splitlines()
        if len(tb) > 40:
            tb = ["..."] + tb[-40:]
        raise AssertionError(
            f"{name}: {len(errs)} error(s) in widget callbacks (outside any "
            "Output widget; JupyterLab's log console shows them):\n" + "\n".join(tb)
        )


def _notebook_state(page: Any, path: str) -> dict[str, Any] | None:
    state = page.evaluate(_STATE_JS, [NOTEBOOK, path])
    if state is None and page.evaluate("() => window.jupyterapp === undefined"):
        raise RuntimeError(
            "window.jupyterapp is missing: start jupyter lab with "
            "--LabApp.expose_app_in_browser=True"
        )
    return state


def _kernel_status(page: Any) -> str:
    loc = page.locator(KERNEL_STATUS)
    return loc.first.inner_text(timeout=2000).strip() if loc.count() else "(no kernel status)"


def _dialog_text(page: Any) -> str | None:
    dlg = page.locator(".jp-Dialog")
    return dlg.first.inner_text().strip() if dlg.count() else None


def _format_errors(errors: list[dict[str, Any]], sources: list[str], name: str) -> str:
    parts = [f"{name}: {len(errors)} cell(s) show an error after Run All"]
    for err in errors:
        src = sources[err["code"]] if err["code"] < len(sources) else "(source not found)"
        src_lines = src.strip().splitlines()
        if len(src_lines) > 25:
            src_lines = src_lines[:25] + [f"... ({len(src_lines) - 25} more lines)"]
        tb = _ANSI.sub("", err["text"]).strip().splitlines()
        if len(tb) > 30:
            tb = ["..."] + tb[-30:]
        parts.append(
            f"--- cell {err['cell'] + 1} (code cell {err['code'] + 1}) source:\n"
            + "\n".join(src_lines)
            + "\n--- error shown:\n"
            + "\n".join(tb)
        )
    return "\n".join(parts)


def _assert_no_errors(page: Any, sources: list[str], name: str) -> dict[str, Any]:
    state = _notebook_state(page, name)
    assert state is not None, f"{name}: the notebook is no longer on the page"
    if state["errors"]:
        raise AssertionError(_format_errors(state["errors"], sources, name))
    return state


def _wait_idle(page: Any, timeout_s: float, what: str) -> None:
    from playwright.sync_api import expect

    try:
        expect(page.locator(KERNEL_STATUS)).to_have_text(_IDLE, timeout=timeout_s * 1000)
    except AssertionError as exc:
        dlg = _dialog_text(page)
        raise AssertionError(
            f"{what}: kernel not idle after {timeout_s:.0f} s (status bar: "
            f"{_kernel_status(page)!r}; dialog: {dlg!r})"
        ) from exc


def run_notebook(
    page: Any,
    server: LabServer,
    nb_copy: Path,
    *,
    timeout_s: float = 240.0,
    shot_dir: Path | None = None,
) -> LabRun:
    """Open ``nb_copy`` (inside ``server.root``), Run All, wait, and fail on any error output."""
    name = nb_copy.relative_to(server.root).as_posix()
    run = LabRun(notebook=name)
    sources = code_sources(nb_copy)
    nonempty = [i for i, s in enumerate(sources) if s.strip()]
    t = t0 = time.perf_counter()
    page.goto(server.url(name))
    page.locator(NOTEBOOK).wait_for(state="visible", timeout=60_000)
    # more room for the notebook in the screenshots: fold the file browser away
    page.evaluate(
        "() => { const s = window.jupyterapp && window.jupyterapp.shell;"
        " if (s && !s.leftCollapsed) s.collapseLeft(); }"
    )
    t = run.mark("open_s", t)
    _wait_idle(page, 90, f"{name}: waiting for the kernel to start")
    t = run.mark("kernel_idle_s", t)
    page.get_by_role("menuitem", name="Run", exact=True).click()
    page.locator(RUN_ALL).click()

    deadline = time.monotonic() + timeout_s
    idle_since = None
    while True:
        state = _notebook_state(page, name)
        prompts = state["prompts"] if state else []
        busy = any("*" in p for p in prompts)
        counted = all(
            re.fullmatch(r"\[\d+\]:", prompts[i] or "") for i in nonempty if i < len(prompts)
        ) and len(prompts) == len(sources)
        idle = bool(_IDLE.search(_kernel_status(page)))
        if state and not busy and idle and (counted or state["errors"]):
            idle_since = idle_since or time.monotonic()
            if time.monotonic() - idle_since > 0.5:  # let the last outputs and widgets render
                break
        else:
            idle_since = None
        if time.monotonic() > deadline:
            if shot_dir is not None:
                run.screenshots.append(_screenshot(page, shot_dir, nb_copy.stem, "timeout"))
            pending = [
                i + 1
                for i in nonempty
                if i < len(prompts) and not re.fullmatch(r"\[\d+\]:", prompts[i])
            ]
            raise AssertionError(
                f"{name}: Run All did not finish within {timeout_s:.0f} s; kernel status "
                f"{_kernel_status(page)!r}; code cells not (yet) run: {pending}; "
                f"dialog: {_dialog_text(page)!r}"
            )
        time.sleep(0.25)
    run.mark("run_all_s", t)
    run.timings["total_to_executed_s"] = round(time.perf_counter() - t0, 2)
    state = _assert_no_errors(page, sources, name)
    run.stderr = state["stderr"]
    return run


def _screenshot(page: Any, shot_dir: Path, stem: str, label: str) -> Path:
    shot_dir.mkdir(parents=True, exist_ok=True)
    path = shot_dir / f"{stem}-{label}.png"
    page.screenshot(path=str(path))
    return path


# The figure: the first PNG <img> in the main widget, an inline matplotlib figure in an Output
# (a data: URL) or an ipywidgets.Image (a blob: URL, renewed on every re-render, so its bytes
# are hashed: a new URL with the same picture is no change).
_FIGURE_JS = """
async (sel) => {
  const w = document.querySelector(sel);
  if (!w) return null;
  const imgs = [...w.querySelectorAll(
      '.widget-output img, .jp-OutputArea-output img, img.widget-image')].filter(
      i => /^(data:image\\/png|blob:)/.test(i.getAttribute('src') || ''));
  if (!imgs.length) return null;
  const src = imgs[0].getAttribute('src');
  if (!src.startsWith('blob:')) return src;
  try {
    const bytes = new Uint8Array(await (await fetch(src)).arrayBuffer());
    let h = 2166136261;
    for (const b of bytes) h = Math.imul(h ^ b, 16777619) >>> 0;
    return 'png:' + bytes.length + ':' + h;
  } catch (e) {
    return null;  // revoked by a newer value meanwhile
  }
}
"""
_PNG_SRC_JS = f"async ([sel]) => await ({_FIGURE_JS})(sel)"


def _figure(page: Any, sel: str) -> str | None:
    """The main widget's figure: its data: URL, or a hash of an Image widget's PNG bytes."""
    return page.evaluate(_PNG_SRC_JS, [sel])


def _wait_figure(
    page: Any, sel: str, timeout_s: float, *, differs_from: str | None = None
) -> tuple[str, float] | None:
    """Poll (page.wait_for_function does not await promises) until there is a figure that
    differs from ``differs_from``; return it and when it was seen, or None on timeout."""
    deadline = time.perf_counter() + timeout_s
    while True:
        fig = _figure(page, sel)
        now = time.perf_counter()
        if fig is not None and fig != differs_from:
            return fig, now
        if now > deadline:
            return None
        time.sleep(0.02)


def _scroll_to(widget: Any) -> None:
    """Scroll the notebook so that the widget's top is at the top of the view."""
    widget.evaluate("e => e.scrollIntoView({block: 'start'})")
    time.sleep(0.2)


def _settle(
    page: Any, sel: str, name: str, *, quiet_s: float = 0.75, timeout_s: float = 60.0
) -> None:
    """Wait until the kernel is idle and the figure unchanged for ``quiet_s`` (each key press
    queues one redraw, and the kernel is briefly idle between them)."""
    deadline = time.monotonic() + timeout_s
    last, since = None, time.monotonic()
    while time.monotonic() < deadline:
        idle = bool(_IDLE.search(_kernel_status(page)))
        src = _figure(page, sel)
        if not idle or src != last:
            last, since = src, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.1)
    raise AssertionError(
        f"{name}: after moving the main widget the kernel did not settle "
        f"(idle, figure unchanged) within {timeout_s:.0f} s; status bar: "
        f"{_kernel_status(page)!r}"
    )


def _readout(slider: Any) -> str | None:
    loc = slider.locator(".widget-readout")
    if not loc.count() or not loc.first.is_visible():
        return None
    el = loc.first
    text = el.evaluate(
        "e => (e.value !== undefined && e.tagName === 'INPUT') ? e.value : e.textContent"
    )
    return (text or "").strip() or None


def _move_control(page: Any, widget: Any) -> str:
    """Move the main widget's first control; return a description of what was done."""
    slider = widget.locator(".widget-slider").first
    if widget.locator(".widget-slider .noUi-handle").count():
        handle = slider.locator(".noUi-handle").first
        desc = (slider.locator(".widget-label").first.text_content() or "").strip() or "slider"

        # aria-valuenow may be rounded (k1 = -0.28 reads "-0.3"): the readout counts too
        def value() -> tuple[str | None, str | None]:
            return handle.get_attribute("aria-valuenow"), _readout(slider)

        before = value()
        handle.focus()
        for _ in range(3):
            page.keyboard.press("ArrowRight")
        if value() == before:  # already at its maximum
            for _ in range(3):
                page.keyboard.press("ArrowLeft")
        after = value()
        if after == before:
            raise AssertionError(
                f"the slider {desc!r} did not move with the arrow keys "
                f"(aria-valuenow and readout stayed {before!r})"
            )
        before, after = (before[1], after[1]) if before[1] is not None else (before[0], after[0])
        return f"slider {desc!r}: {before} -> {after} (keyboard)"
    for sel, kind in (
        (".widget-toggle-button", "toggle button"),
        (".widget-checkbox input[type='checkbox']", "checkbox"),
        (".widget-toggle-buttons button:not(.mod-active)", "toggle buttons"),
    ):
        loc = widget.locator(sel)
        if loc.count():
            loc.first.click()
            return f"{kind} clicked"
    sel = widget.locator(".widget-dropdown select")
    if sel.count():
        n = sel.first.locator("option").count()
        cur = sel.first.evaluate("s => s.selectedIndex")
        sel.first.select_option(index=(cur + 1) % max(n, 1))
        return f"dropdown option {cur} -> {(cur + 1) % max(n, 1)}"
    raise AssertionError(
        f".{MAIN_WIDGET_CLASS} has no slider (.widget-slider), toggle button, checkbox, "
        "toggle buttons or dropdown to move"
    )


def exercise_main_widget(
    page: Any, run: LabRun, nb_copy: Path, shot_dir: Path, *, update_timeout_s: float = 30.0
) -> LabRun:
    """Move the main widget's first control; require its figure to change, without errors."""
    from playwright.sync_api import Error as PlaywrightError

    name = run.notebook
    sources = code_sources(nb_copy)
    sel = f"{NOTEBOOK} .{MAIN_WIDGET_CLASS}"
    widget = page.locator(sel)
    t = time.perf_counter()
    try:
        widget.first.wait_for(state="visible", timeout=30_000)
    except PlaywrightError as exc:
        raise AssertionError(
            f"{name}: no visible element with class {MAIN_WIDGET_CLASS!r} after Run All "
            f"(the lab's main widget must be a VBox with "
            f"add_class(labkit.widgets.MAIN_WIDGET_CLASS))"
        ) from exc
    n_widgets = widget.count()
    widget = widget.first
    _scroll_to(widget)
    first = _wait_figure(page, sel, 30)
    if first is None:
        raise AssertionError(
            f"{name}: the main widget shows no PNG figure (an Output with "
            "an inline matplotlib figure, or an ipywidgets.Image)"
        )
    before = first[0]
    run.mark("widget_ready_s", t)
    if n_widgets > 1:
        run.control = f"({n_widgets} main widgets; the first one) "
    run.screenshots.append(_screenshot(page, shot_dir, nb_copy.stem, "before"))
    t = time.perf_counter()
    run.control += _move_control(page, widget)
    changed = _wait_figure(page, sel, update_timeout_s, differs_from=before)
    if changed is None:
        _assert_no_errors(page, sources, name)  # an error in the callback explains it best
        _assert_no_callback_errors(page, name)
        raise AssertionError(
            f"{name}: the main widget's figure did not change within "
            f"{update_timeout_s:.0f} s after {run.control}"
        )
    run.update_latency_s = round(changed[1] - t, 3)  # from the first key press or click
    _settle(page, sel, name)
    _assert_no_errors(page, sources, name)
    _scroll_to(widget)
    run.screenshots.append(_screenshot(page, shot_dir, nb_copy.stem, "after"))
    run.mark("widget_update_s", t)
    _assert_no_callback_errors(page, name)  # last: the log console takes room on the page
    return run


def is_required() -> bool:
    """Whether missing browser prerequisites fail (CI) instead of skipping (local runs)."""
    return os.environ.get(REQUIRED_ENV, "").strip().lower() in ("1", "true", "yes")
