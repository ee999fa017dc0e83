"""Kernel-side grading harness: transport only (the judge sends this source into the kernel).

Executed once, before the student's cells, into a private namespace that is not in
``sys.modules`` and holds its state in closures. It registers a handler for one shell
message type with a random name (``labkit_call_<hex>``), so a graded call arrives as a
kernel message, not as a notebook cell: no input transformer, AST transformer, display
hook, ``sys.displayhook`` or ``json`` default encoder of the notebook sees it. For each
case it calls the student's function on inputs sent as plain data and replies with the
return values as plain data (JSON; arrays as ``.npy`` without pickle), encoded with
encoders captured before the student's code ran.

Nothing here is trusted. A notebook can replace this handler and answer anything: it
still has to produce the right values, because the comparison happens in the judge and
the lab's reference implementations are not in the sandbox (the judge refuses them
while their exercise is graded). The call monitor (profile and audit hooks) records
calls of banned functions outside labkit (``cv2.projectPoints``) and attempts to start
processes or switch the hooks off: a deterrent, and a reply without its records is
never taken as clean.
"""


def _codec(np):
    """Return the kernel's plain-data encoder/decoder (captured before student code runs)."""
    import base64
    import io

    b64e, b64d, BytesIO = base64.b64encode, base64.b64decode, io.BytesIO
    np_save, np_load, ndarray, generic, asarray = (
        np.save,
        np.load,
        np.ndarray,
        np.generic,
        np.asarray,
    )
    _type, _isinstance, _len = type, isinstance, len
    MAX_DEPTH, MAX_LEN, MAX_STR = 8, 100_000, 10_000

    class Reject(Exception):
        pass

    def enc(x, depth, budget):
        if depth > MAX_DEPTH:
            raise Reject("the value is nested too deeply")
        t = _type(x)
        if x is None:
            return {"t": "none"}
        if t is bool:
            return {"t": "bool", "v": x}
        if t is int:
            if -(2**63) <= x < 2**63:
                return {"t": "int", "v": x}
            raise Reject("an integer too large to be a result")
        if t is float:
            return {"t": "float", "v": x}
        if t is str:
            if _len(x) > MAX_STR:
                raise Reject("a string longer than 10000 characters")
            return {"t": "str", "v": x}
        if t is list or t is tuple:
            if _len(x) > MAX_LEN:
                raise Reject(f"a {t.__name__} with more than {MAX_LEN} items")
            budget[0] -= _len(x)
            if budget[0] < 0:
                raise Reject("a value with too many elements")
            return {"t": t.__name__, "v": [enc(v, depth + 1, budget) for v in x]}
        if t is dict:
            if _len(x) > 1000:
                raise Reject("a dict with more than 1000 keys")
            out = {}
            for k in x:
                if _type(k) is not str:
                    raise Reject("a dict whose keys are not strings")
                out[k] = enc(x[k], depth + 1, budget)
            return {"t": "dict", "v": out}
        if t is ndarray or (_isinstance(x, generic) and t.__module__ == "numpy"):
            arr = x if t is ndarray else asarray(x)
            if _type(arr) is not ndarray or arr.dtype.kind not in "biuf" or arr.dtype.hasobject:
                raise Reject(f"a numpy array of dtype {arr.dtype} (expected numbers)")
            budget[0] -= int(arr.size)
            if budget[0] < 0 or arr.ndim > 8:
                raise Reject("an array too large to be a result")
            buf = BytesIO()
            np_save(buf, arr.copy(order="C"), allow_pickle=False)
            return {"t": "nd", "npy": b64e(buf.getvalue()).decode("ascii")}
        raise Reject("not plain data (return numbers, numpy arrays, lists, tuples or dicts)")

    def dec(x):
        t = x["t"]
        if t == "none":
            return None
        if t in ("bool", "int", "float", "str"):
            return x["v"]
        if t == "list":
            return [dec(v) for v in x["v"]]
        if t == "tuple":
            return tuple(dec(v) for v in x["v"])
        if t == "dict":
            return {k: dec(v) for k, v in x["v"].items()}
        if t == "nd":
            return np_load(BytesIO(b64d(x["npy"])), allow_pickle=False)
        raise Reject(f"unknown tag {t!r}")

    return enc, dec, Reject


def _inputs(np, signature):
    """Return ``changed(fn, before, after)``: the inputs a call changed in place.

    A list of ``[parameter name, position (1-based, 0 for a keyword), values changed,
    values]``; the judge turns it into the same message as ``labkit.check``.
    """
    ndarray, asarray, isnan, count_nonzero = np.ndarray, np.asarray, np.isnan, np.count_nonzero
    _type, _isinstance, _len, _str = type, isinstance, len, str

    def count(before, after):
        if _isinstance(before, ndarray) or _isinstance(after, ndarray):
            a, b = asarray(before), asarray(after)
            if a.shape != b.shape or a.dtype != b.dtype:
                return max(a.size, b.size, 1), max(a.size, 1)
            same = a == b
            if a.dtype.kind in "fc":
                same = same | (isnan(a) & isnan(b))
            return int(a.size - count_nonzero(same)), int(a.size)
        if _type(before) in (list, tuple) and _type(after) in (list, tuple):
            if _len(before) != _len(after):
                return max(_len(before), 1), max(_len(before), 1)
            n_c = n_t = 0
            for x, y in zip(before, after):  # noqa: B905 - same length
                c, t = count(x, y)
                n_c, n_t = n_c + c, n_t + t
            return n_c, n_t
        if _type(before) is dict and _type(after) is dict:
            if before.keys() != after.keys():
                return max(_len(before), 1), max(_len(before), 1)
            n_c = n_t = 0
            for k in before:
                c, t = count(before[k], after[k])
                n_c, n_t = n_c + c, n_t + t
            return n_c, n_t
        try:
            same = bool(before == after)
        except BaseException:  # noqa: BLE001 - an odd object: assume unchanged
            same = True
        return (0 if same else 1), 1

    def changed(fn, before, after):
        try:
            names = [
                p.name
                for p in signature(fn).parameters.values()
                if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
            ]
        except BaseException:  # noqa: BLE001 - no signature: positions only
            names = []
        out = []
        (b_args, b_kwargs), (a_args, a_kwargs) = before, after
        for i in range(min(_len(b_args), _len(a_args))):
            n_c, n_t = count(b_args[i], a_args[i])
            if n_c:
                out.append([_str(names[i]) if i < _len(names) else "", i + 1, n_c, n_t])
        for k in b_kwargs:
            n_c, n_t = count(b_kwargs[k], a_kwargs.get(k))
            if n_c:
                out.append([_str(k), 0, n_c, n_t])
        return out[:8]

    return changed


def _install(config_json, ip):
    import inspect
    import json
    import sys
    import threading
    import traceback

    import numpy as np

    cfg = json.loads(config_json)
    msg_type = cfg["msg_type"]
    entries = [tuple(e) for e in cfg["entries"]]
    setprofile, getprofile, thr_setprofile = sys.setprofile, sys.getprofile, threading.setprofile
    encoder = json.JSONEncoder(ensure_ascii=True, allow_nan=True, separators=(",", ":"))
    loads = json.JSONDecoder().decode
    modules = sys.modules
    _type, _isinstance, _len, _str, _id, _getattr = (
        type,
        isinstance,
        len,
        str,
        id,
        getattr,
    )
    user_ns = ip.user_ns
    kernel = ip.kernel
    session_send = kernel.session.send
    MAX_ELEMS = 20_000_000
    enc, dec, Reject = _codec(np)
    changed = _inputs(np, inspect.signature)
    extract_tb = traceback.extract_tb
    cell_name = getattr(getattr(ip, "compile", None), "format_code_name", None)
    # (not "sys.setprofile": every thread started after arming calls it to install ours;
    # the monitor checks the hook itself around each call instead)
    TAMPER = {
        "sys.settrace",
        "ctypes.dlopen",
        "ctypes.dlsym",
        "ctypes.addressof",
        "ctypes.cdata",
        "ctypes.string_at",
        "ctypes.wstring_at",
    }
    PROCESS = {
        "os.fork",
        "os.forkpty",
        "os.system",
        "os.exec",
        "os.posix_spawn",
        "os.spawn",
        "subprocess.Popen",
        "pty.spawn",
    }
    state: dict = {"armed": False, "current": None, "self": False, "threads": 0}
    records: list = []
    code_cache: dict = {}
    c_cache: dict = {}

    def record(kind, what):
        if state["armed"] and _len(records) < 200:
            records.append((kind, _str(what)[:120], state["current"]))

    def match(mod, qual):
        for e_mod, e_qual in entries:
            if mod == e_mod and (qual == e_qual or qual.startswith(e_qual + ".")):
                return True
        return False

    def match_identity(fn):
        for e_mod, e_qual in entries:
            obj = modules.get(e_mod)
            for part in e_qual.split(".") if obj is not None else ():
                obj = _getattr(obj, part, None)
            if obj is not None and obj is fn:
                return True
        return False

    def prof(frame, event, arg):
        if event == "call":
            code = frame.f_code
            hit = code_cache.get(code)
            if hit is None:
                hit = match(frame.f_globals.get("__name__"), code.co_qualname)
                code_cache[code] = hit
            if hit:
                record("banned", f"{frame.f_globals.get('__name__')}.{code.co_qualname}")
        elif event == "c_call":
            key = _id(arg)
            hit = c_cache.get(key)
            if hit is None:
                mod = _getattr(arg, "__module__", None)
                if mod is None:
                    mod = _getattr(_getattr(arg, "__self__", None), "__name__", None)
                qual = _getattr(arg, "__qualname__", None) or _getattr(arg, "__name__", "")
                hit = match(mod if _type(mod) is str else None, qual if _type(qual) is str else "")
                if not hit and mod is None:
                    hit = match_identity(arg)
                c_cache[key] = hit
            if hit:
                where = _getattr(arg, "__module__", None) or "cv2"
                record("banned", f"{where}.{_getattr(arg, '__qualname__', '?')}")

    def audit(event, args):
        if not state["armed"] or state["self"]:
            return
        if event in TAMPER:
            record("tamper", event)
        elif event in PROCESS:
            record("process", event)

    # Threads started with the low-level ``_thread`` API never get threading's profile
    # hook: while armed, every new thread installs the monitor itself (a deterrent, like
    # the whole in-kernel monitor).
    import _thread

    raw_start = _thread.start_new_thread

    def start_new_thread(function, args, kwargs=None):
        kwargs = {} if kwargs is None else kwargs
        if not (state["armed"] and entries):
            return raw_start(function, args, kwargs)

        def hooked(*a, **k):
            setprofile(prof)
            return function(*a, **k)

        return raw_start(hooked, args, kwargs)

    for owner, attr in (
        (_thread, "start_new_thread"),
        (_thread, "start_new"),
        (threading, "_start_new_thread"),
    ):
        if _getattr(owner, attr, None) is raw_start:
            setattr(owner, attr, start_new_thread)

    def set_hooks(on):
        state["self"] = True
        try:
            if entries:
                setprofile(prof if on else None)
                thr_setprofile(prof if on else None)
        finally:
            state["self"] = False

    def hooks_ok():
        return not entries or getprofile() is prof

    def error_name(exc):
        """Return the exception's class name if it is one of Python's own, else "Exception"."""
        t = _type(exc)
        name = _getattr(t, "__name__", "Exception")
        if _type(name) is not str or _getattr(t, "__module__", "") != "builtins":
            return "Exception"
        return name

    def short_error(exc):
        try:
            msg = _str(exc)
        except BaseException:  # noqa: BLE001
            msg = "(unprintable message)"
        if _type(msg) is not str:
            msg = ""
        return error_name(exc), msg[:300]

    def where(exc):
        """Return the student's line that raised: the deepest frame in a notebook cell."""
        try:
            frames = [
                f
                for f in extract_tb(exc.__traceback__)
                if cell_name is not None and cell_name(f.filename) is not None
            ]
        except BaseException:  # noqa: BLE001 - no location then
            return None
        if not frames:
            return None
        f = frames[-1]
        return [_str(f.name)[:60], int(f.lineno or 0), _str(f.line or "")[:160]]

    def run(name, kind, cases):
        results = []
        interrupted = False
        for case in cases:
            if interrupted:
                results.append({"ok": False, "error": "interrupted"})
                continue
            if not hooks_ok():
                record("tamper", "the call monitor had been switched off")
                set_hooks(True)
            try:
                if name not in user_ns:
                    results.append({"ok": False, "missing": True})
                    continue
                obj = user_ns[name]
                state["current"] = name
                if kind == "variable":
                    value = obj
                elif not callable(obj):
                    state["current"] = None
                    results.append({"ok": False, "not_callable": _str(_type(obj).__name__)[:60]})
                    continue
                else:
                    args, kwargs = dec(case["args"]), dec(case["kwargs"])
                    before = (dec(case["args"]), dec(case["kwargs"]))
                    try:
                        value = obj(*args, **kwargs)
                    finally:
                        if not hooks_ok():
                            record("tamper", "the call monitor was switched off during the call")
                            set_hooks(True)
                    moved = changed(obj, before, (args, kwargs))
                state["current"] = None
                try:
                    results.append({"ok": True, "value": enc(value, 0, [MAX_ELEMS])})
                    if kind != "variable" and moved:
                        results[-1]["changed"] = moved
                except Reject as exc:
                    results.append({"ok": False, "bad_value": exc.args[0]})
                except RecursionError:
                    results.append({"ok": False, "bad_value": "a value nested too deeply"})
            except KeyboardInterrupt:
                state["current"] = None
                interrupted = True
                results.append({"ok": False, "error": "interrupted"})
            except BaseException as exc:  # SystemExit too: student code cannot stop the grader
                state["current"] = None
                ename, msg = short_error(exc)
                results.append({"ok": False, "ename": ename, "error": msg})
                line = where(exc)
                if line is not None:
                    results[-1]["where"] = line
        return results

    def handler(stream, ident, parent):
        content = parent.get("content", {})
        if not state["armed"]:
            state["threads"] = threading.active_count()
            state["armed"] = True
            set_hooks(True)
        try:
            cases = loads(content["payload"])
            results = run(str(content["name"]), str(content["kind"]), cases)
        except KeyboardInterrupt:
            results = [{"ok": False, "error": "interrupted"}]
        sent = [list(r) for r in records]
        del records[:]
        text = encoder.encode(
            {
                "nonce": content.get("nonce"),
                "results": results,
                "records": sent,
                "monitor": {"armed": True, "hooks": hooks_ok(), "threads": state["threads"]},
            }
        )
        session_send(stream, msg_type.replace("_request", "_reply"), {"text": text}, parent, ident)

    sys.addaudithook(audit)
    kernel.shell_handlers[msg_type] = handler


if "__labkit_config__" in globals():  # executed by the judge's first cell (else: imported by tests)
    _install(globals()["__labkit_config__"], globals()["get_ipython"]())  # both given by the judge
