"""Reading recordings back (rerun-sdk 0.41: ``rerun.chunk.RrdReader``; ``rerun.dataframe`` is gone)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError

_CONTROL = "rerun.controls.RowId"


@dataclass
class EntitySummary:
    path: str
    static: bool = False      # has static data
    temporal: bool = False    # has data on a timeline
    rows: int = 0
    components: set = field(default_factory=set)
    times: dict = field(default_factory=dict)   # timeline -> set of index values (ints: sequence or ns)


@dataclass
class Summary:
    path: str
    application_id: str
    recordings: int
    blueprints: int
    blueprint_views: int
    entities: dict           # entity path -> EntitySummary
    timelines: dict          # timeline -> sorted array of distinct index values over all entities
    timeline_kinds: dict = field(default_factory=dict)   # timeline -> "sequence" | "duration" | "timestamp"

    def timeline_length(self, timeline: str, entity: str | None = None) -> int:
        """Number of distinct times on ``timeline`` (over the recording, or for one entity)."""
        if entity is None:
            return len(self.timelines.get(timeline, ()))
        return len(self.entities[_norm(entity)].times.get(timeline, ()))

    def to_dict(self) -> dict:
        return {"path": self.path, "application_id": self.application_id, "recordings": self.recordings,
                "blueprints": self.blueprints, "blueprint_views": self.blueprint_views,
                "timelines": {k: {"kind": self.timeline_kinds.get(k), "length": len(v), "first": _py(v[0]) if len(v) else None,
                                  "last": _py(v[-1]) if len(v) else None} for k, v in self.timelines.items()},
                "entities": {k: {"static": e.static, "temporal": e.temporal, "rows": e.rows, "components": sorted(e.components),
                                 "timelines": {t: len(s) for t, s in e.times.items()}}
                             for k, e in sorted(self.entities.items())}}


def _py(v):
    return v.item() if isinstance(v, np.generic) else v


def _norm(entity: str) -> str:
    return entity if entity.startswith("/") else "/" + entity


def _reader(path):
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"recording {str(p)!r} does not exist")
    from rerun.chunk import RrdReader

    try:
        return RrdReader(p)
    except Exception as e:  # noqa: BLE001 - rerun raises several types for files that are not recordings
        raise ParameterError(f"cannot read {str(p)!r} as a rerun recording: {str(e).splitlines()[0] if str(e) else e}") from None


def _index_values(col) -> np.ndarray:
    import pyarrow as pa

    if pa.types.is_integer(col.type):
        return np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.int64)
    return np.asarray(col.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=np.int64)  # duration/timestamp → ns


def _kind_of(col) -> str:
    import pyarrow as pa

    if pa.types.is_duration(col.type):
        return "duration"
    if pa.types.is_timestamp(col.type):
        return "timestamp"
    return "sequence"


def summarize(path) -> Summary:
    """Entities (static or not, rows, components, distinct times per timeline) and timeline lengths."""
    r = _reader(path)
    recs = r.recordings()
    if not recs:
        raise ParameterError(f"{str(path)!r} holds no recording")
    blueprints = r.blueprints()
    views = 0
    if blueprints:
        views = len({str(ch.entity_path).split("/")[2] for ch in r.stream(store=blueprints[-1])
                     if str(ch.entity_path).startswith("/view/")})
    entities: dict[str, EntitySummary] = {}
    timelines: dict[str, set] = {}
    kinds: dict[str, str] = {}
    for ch in r.stream(store=recs[0]):
        ep = str(ch.entity_path)
        e = entities.setdefault(ep, EntitySummary(ep))
        e.rows += ch.num_rows
        e.static |= bool(ch.is_static)
        e.temporal |= not ch.is_static
        batch = ch.to_record_batch()
        names = set(ch.timeline_names)
        for f in batch.schema:
            if f.name == _CONTROL or f.name in names:
                continue
            e.components.add(f.name)
        for t in names:
            kinds.setdefault(t, _kind_of(batch.column(t)))
            vals = _index_values(batch.column(t))
            e.times.setdefault(t, set()).update(vals.tolist())
            timelines.setdefault(t, set()).update(vals.tolist())
    return Summary(str(path), recs[0].application_id, len(recs), len(blueprints), views, entities,
                   {t: np.array(sorted(v), dtype=np.int64) for t, v in sorted(timelines.items())}, kinds)


def scalar_series(path, entity: str, timeline: str = "step"):
    """(times, values) of a ``Scalars`` entity, sorted by time (times: sequence numbers or ns)."""
    r = _reader(path)
    ts, vs = [], []
    want = _norm(entity)
    for ch in r.stream():
        if str(ch.entity_path) != want or ch.is_static:
            continue
        b = ch.to_record_batch()
        if "Scalars:scalars" not in b.schema.names or timeline not in b.schema.names:
            continue
        ts.append(_index_values(b.column(timeline)))
        vs.append(np.array([v[0] if v else np.nan for v in b.column("Scalars:scalars").to_pylist()], dtype=float))
    if not ts:
        raise ParameterError(f"no scalar series {entity!r} on timeline {timeline!r} in {str(path)!r}")
    t, v = np.concatenate(ts), np.concatenate(vs)
    o = np.argsort(t, kind="stable")
    return t[o], v[o]


def component_at(path, entity: str, component: str, timeline: str, time: int):
    """The value (as a Python list) of ``component`` of ``entity`` logged at exactly ``time`` on ``timeline``."""
    r = _reader(path)
    want = _norm(entity)
    for ch in r.stream():
        if str(ch.entity_path) != want or ch.is_static:
            continue
        b = ch.to_record_batch()
        if component not in b.schema.names or timeline not in b.schema.names:
            continue
        t = _index_values(b.column(timeline))
        hit = np.flatnonzero(t == time)
        if hit.size:
            return b.column(component)[int(hit[-1])].as_py()
    raise ParameterError(f"no {component!r} of {entity!r} at {timeline} = {time} in {str(path)!r}")


def _kind(e: EntitySummary) -> str:
    return "both" if e.static and e.temporal else ("static" if e.static else "temporal")


def format_summary(s: Summary) -> str:
    lines = [f"{s.path}: application {s.application_id!r}, {s.recordings} recording(s), "
             f"{s.blueprints} blueprint(s) with {s.blueprint_views} view(s)"]
    for t, v in s.timelines.items():
        kind = s.timeline_kinds.get(t, "sequence")
        if not len(v):
            rng = "empty"
        elif kind == "duration":
            rng = f"{v[0] * 1e-9:.6g} … {v[-1] * 1e-9:.6g} s"
        else:
            rng = f"{v[0]} … {v[-1]}"
        lines.append(f"timeline {t!r} ({kind}): {len(v)} distinct times ({rng})")
    tl = list(s.timelines)
    w = max([len(k) for k in s.entities] + [6])
    lines.append(f"{'entity':<{w}}  {'kind':>8}  {'rows':>6}  " + "  ".join(f"{t:>10}" for t in tl) + "  components")
    for k, e in sorted(s.entities.items()):
        comps = ", ".join(sorted({c.split(":")[0] for c in e.components}))
        lines.append(f"{k:<{w}}  {_kind(e):>8}  {e.rows:>6}  "
                     + "  ".join(f"{len(e.times.get(t, ())):>10}" for t in tl) + f"  {comps}")
    return "\n".join(lines)
