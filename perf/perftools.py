"""Google Benchmark JSON files (perf/run's output) for perf/compare,
perf/check and perf/dashboard: reading, comparing, merging. Standard library only.

A file becomes a Result: its context (a dict of strings) and one Entry per
benchmark run name. Repetitions and aggregates collapse into one time per
benchmark: the "median" aggregate when the file has one, else the "mean"
aggregate, else the median of the plain iterations (one repetition: its time).
Benchmarks that were skipped or failed (error_occurred / skipped) are kept with
their message and no time.
"""

import json
import math
import re

UNIT_TO_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


class BenchFileError(Exception):
    """A file that is missing, not JSON or not Google Benchmark JSON."""


class Entry:
    __slots__ = ("name", "time_ms", "source", "repetitions", "error", "label", "counters", "raw")

    def __init__(self, name):
        self.name = name
        self.time_ms = None      # float, None for a skipped/failed benchmark
        self.source = ""         # "median", "mean", "iterations", "single"
        self.repetitions = 0
        self.error = None        # message of a skipped/failed benchmark
        self.label = ""
        self.counters = {}
        self.raw = []            # the file's benchmark objects of this run name


class Result:
    def __init__(self, path, context, entries, raw_context=None):
        self.path = path
        self.raw_context = raw_context if raw_context is not None else dict(context)
        self.context = context   # dict str -> str
        self.entries = entries   # dict run name -> Entry, in file order

    def commit(self):
        return self.context.get("git_commit", "unknown")

    def date(self):
        """Commit date when perf/run recorded one (git_date), else run date."""
        d = self.context.get("git_date", "")
        return d if d and d != "unknown" else self.context.get("date", "")


_THREADS_RE = re.compile(r"/threads:(\d+)(?=/|$)")


def threads_of(name):
    """The hmesh thread count in a benchmark name ('.../threads:2/...'), or None."""
    m = _THREADS_RE.search(name)
    return int(m.group(1)) if m else None


def family_of(name):
    """The name without its '/threads:N' part: benchmarks that differ only in
    the thread count share a family."""
    return _THREADS_RE.sub("", name, count=1)


def _median(values):
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def _time_ms(b, where, metric):
    unit = b.get("time_unit", "ns")
    if unit not in UNIT_TO_MS:
        raise BenchFileError(f"{where}: unknown time_unit {unit!r}")
    t = b.get(metric)
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
        raise BenchFileError(f"{where}: {metric} must be a finite non-negative number, got {t!r}")
    return float(t) * UNIT_TO_MS[unit]


def _failed(b):
    if b.get("error_occurred") is True:
        return b.get("error_message") or "error"
    skipped = b.get("skipped")
    if skipped not in (None, False, 0, "", "NotSkipped"):
        return b.get("skip_message") or b.get("error_message") or "skipped"
    return None


def load(path, metric="real_time"):
    """Read one file; raises BenchFileError with a one-line reason."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise BenchFileError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        doc = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise BenchFileError(f"{path}: not UTF-8 text (byte {e.start})") from None
    except json.JSONDecodeError as e:
        raise BenchFileError(f"{path}:{e.lineno}:{e.colno}: not valid JSON: {e.msg}") from None
    except RecursionError:
        raise BenchFileError(f"{path}: JSON nested too deeply") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("benchmarks"), list):
        raise BenchFileError(f"{path}: not Google Benchmark JSON (no \"benchmarks\" list)")
    ctx = doc.get("context", {})
    if not isinstance(ctx, dict):
        raise BenchFileError(f"{path}: \"context\" must be an object")
    context = {str(k): (v if isinstance(v, str) else json.dumps(v)) for k, v in ctx.items()}

    aggregates = {}   # run name -> {aggregate name: ms}
    iterations = {}   # run name -> [ms]
    entries = {}
    for i, b in enumerate(doc["benchmarks"]):
        where = f"{path}: benchmarks[{i}]"
        if not isinstance(b, dict):
            raise BenchFileError(f"{where}: not an object")
        name = b.get("name")
        if not isinstance(name, str) or not name:
            raise BenchFileError(f"{where}: no \"name\" string")
        run_name = b.get("run_name", name)
        if not isinstance(run_name, str) or not run_name:
            raise BenchFileError(f"{where}: \"run_name\" must be a non-empty string")
        e = entries.get(run_name)
        if e is None:
            e = entries[run_name] = Entry(run_name)
        e.raw.append(b)
        if isinstance(b.get("label"), str) and b["label"]:
            e.label = b["label"]
        err = _failed(b)
        if err is not None:
            e.error = str(err)
            continue
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_unit", "time") != "time":
                continue  # cv is a percentage, not a time
            agg = b.get("aggregate_name")
            if not isinstance(agg, str):
                raise BenchFileError(f"{where}: aggregate without \"aggregate_name\"")
            aggregates.setdefault(run_name, {})[agg] = _time_ms(b, where, metric)
        else:
            iterations.setdefault(run_name, []).append(_time_ms(b, where, metric))
            for k, v in b.items():
                if k in ("real_time", "cpu_time", "iterations", "repetitions",
                         "repetition_index", "family_index", "per_family_instance_index"):
                    continue
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    e.counters[k] = float(v)

    for run_name, e in entries.items():
        aggs = aggregates.get(run_name, {})
        its = iterations.get(run_name, [])
        e.repetitions = len(its)
        if "median" in aggs:
            e.time_ms, e.source = aggs["median"], "median"
        elif "mean" in aggs:
            e.time_ms, e.source = aggs["mean"], "mean"
        elif its:
            e.time_ms = _median(its)
            e.source = "single" if len(its) == 1 else "iterations"
        if e.time_ms is not None:
            e.error = None  # some repetitions ran: use them
        elif e.error is None:
            e.error = "no time in the file"
    return Result(path, context, entries, ctx)


def _num(x):
    return f"{x:.0f}" if x >= 100 else f"{x:.1f}" if x >= 10 else f"{x:.2f}"


def fmt_ms(t):
    """A time in ms as 3 significant digits with a unit that fits (no exponents)."""
    if t is None:
        return "-"
    if t >= 1000:
        return _num(t / 1000) + " s"
    if t >= 1:
        return _num(t) + " ms"
    if t >= 1e-3:
        return _num(t * 1e3) + " us"
    return _num(t * 1e6) + " ns"


def load_avg(result):
    """The 1-minute load average when the run started (Google Benchmark's
    context), or None."""
    try:
        v = json.loads(result.context.get("load_avg", "null"))
        return float(v[0]) if isinstance(v, list) and v else None
    except (ValueError, TypeError):
        return None


def merge_min(results, path="(merged)"):
    """One Result from several runs of the same suite: per benchmark the run
    with the lowest time (the least disturbed by other load on the machine).
    The context is the first run's plus merged_runs; a benchmark that has no
    time in any run keeps its first error."""
    if not results:
        raise ValueError("merge_min needs at least one result")
    entries = {}
    for r in results:
        for name, e in r.entries.items():
            best = entries.get(name)
            if best is None or (e.time_ms is not None and
                                (best.time_ms is None or e.time_ms < best.time_ms)):
                entries[name] = e
    ctx = dict(results[0].raw_context)
    ctx["merged_runs"] = str(len(results))
    context = dict(results[0].context)
    context["merged_runs"] = str(len(results))
    return Result(path, context, entries, ctx)


def write_json(result, path):
    """Write a Result as Google Benchmark JSON (context + the original
    benchmark objects of each entry), atomically."""
    import os
    import tempfile
    doc = {"context": result.raw_context,
           "benchmarks": [b for e in result.entries.values() for b in e.raw]}
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".json")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a results file is not
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


class Row:
    __slots__ = ("name", "old", "new", "ratio", "status", "note")

    def __init__(self, name, old, new, ratio, status, note):
        self.name, self.old, self.new, self.ratio = name, old, new, ratio
        self.status, self.note = status, note


def compare(old, new, threshold, min_ms=0.0, keep=None, short_ms=0.0, short_widen=1.0):
    """Per benchmark (new's order, then those only in old) a Row with status
    one of: regression, slower-floor, faster, same, only-new, only-old, skipped.
    ratio = new / old. Only 'regression' should fail a check. Below the floor
    (old and new both under min_ms), and for a short benchmark (old under
    short_ms) up to threshold * short_widen, a slower one is 'slower-floor'."""
    names = [n for n in new.entries if keep is None or keep(n)]
    names += [n for n in old.entries if n not in new.entries and (keep is None or keep(n))]
    rows = []
    for n in names:
        o, w = old.entries.get(n), new.entries.get(n)
        ot = o.time_ms if o else None
        nt = w.time_ms if w else None
        if o is None:
            rows.append(Row(n, None, nt, None, "only-new", "only in new (not in the baseline)"))
        elif w is None:
            rows.append(Row(n, ot, None, None, "only-old", "only in old (missing from new)"))
        elif ot is None or nt is None:
            which = "both" if ot is None and nt is None else ("old" if ot is None else "new")
            msg = (o.error if ot is None else w.error) or "no time"
            rows.append(Row(n, ot, nt, None, "skipped", f"skipped in {which}: {msg}"))
        else:
            r = nt / ot if ot > 0 else (math.inf if nt > 0 else 1.0)
            if r > threshold:
                if ot < min_ms and nt < min_ms:
                    rows.append(Row(n, ot, nt, r, "slower-floor", f"slower, below the {min_ms:g} ms floor"))
                elif ot < short_ms and r <= threshold * short_widen:
                    rows.append(Row(n, ot, nt, r, "slower-floor", f"slower, short benchmark "
                                    f"(< {short_ms:g} ms): within {threshold * short_widen:g}x"))
                else:
                    rows.append(Row(n, ot, nt, r, "regression", f"REGRESSION (> {threshold:g}x)"))
            elif r < 1.0 / threshold:
                rows.append(Row(n, ot, nt, r, "faster", "faster"))
            else:
                rows.append(Row(n, ot, nt, r, "same", ""))
    return rows


def print_table(rows, out):
    w0 = max([len("benchmark")] + [len(r.name) for r in rows])
    line = "{:<%d}  {:>9}  {:>9}  {:>7}  {}" % w0
    print(line.format("benchmark", "old", "new", "new/old", "").rstrip(), file=out)
    for r in rows:
        ratio = "" if r.ratio is None else (f"{r.ratio:.2f}" if math.isfinite(r.ratio) else "inf")
        old = "" if r.status == "only-new" else fmt_ms(r.old)
        new = "" if r.status == "only-old" else fmt_ms(r.new)
        print(line.format(r.name, old, new, ratio, r.note).rstrip(), file=out)


def summary(rows, threshold):
    c = {}
    for r in rows:
        c[r.status] = c.get(r.status, 0) + 1
    compared = sum(c.get(k, 0) for k in ("regression", "slower-floor", "busy-slower", "faster", "same"))
    s = f"{compared} compared: {c.get('regression', 0)} regressions (> {threshold:g}x), {c.get('faster', 0)} faster"
    if c.get("slower-floor"):
        s += f", {c['slower-floor']} slower below the floor"
    s += (f"; {c.get('only-new', 0)} only in new, {c.get('only-old', 0)} only in old, "
          f"{c.get('skipped', 0)} skipped")
    return s
