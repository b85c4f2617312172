"""The model's JSON schema: parse and validate a model object, and write one back.

Every problem raises :class:`~core.errors.ModelError` naming the model, the
segment or joint and the key at fault.  The format is documented by example in
``presets/*.json``.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any, Mapping, Sequence

import numpy as np

from .. import jsonio
from ..errors import ModelError
from .parts import LEARNED_JOINTS, TORSO_DIRECTIONS, Align, Hinge, Learned, Limit, Prior, Segment, Twist


#: Bounds on a model: joints (with midpoints), segments, and each positive segment length
#: (relative units; the solver squares lengths and pixel spans, which must stay finite).
#: One frame of a 1,000-joint chain with a joint to infer reconstructs in a few seconds.
MAX_JOINTS = 1000
MAX_SEGMENTS = 2000
MIN_LENGTH, MAX_LENGTH = 1e-6, 1e6


def _name(value: Any, what: str, source: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ModelError(f"{source}: {what} must be a non-empty string, got {value!r}")
    return value


def _pair(value: Any, what: str, source: str) -> tuple[str, str]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ModelError(f"{source}: {what} must be a list of two joint names, got {value!r}")
    return _name(value[0], what, source), _name(value[1], what, source)


def parse_fields(data: Any, source: str) -> dict[str, Any]:
    """Validate a model's JSON object; returns the keyword arguments of :class:`~.skeleton.Model`."""
    if not isinstance(data, dict):
        raise ModelError(f"{source}: a model must be a JSON object, got {type(data).__name__}")
    known_keys = {"name", "description", "source", "joints", "midpoints", "root", "segments",
                  "height", "prior", "units"}
    extra = sorted(set(data) - known_keys)
    if extra:
        raise ModelError(f"{source}: unknown model key(s) {', '.join(map(repr, extra))}")
    name = _name(data.get("name"), "'name'", source)
    where = f"{source} (model '{name}')" if source != name else f"model '{name}'"

    raw_joints = data.get("joints")
    if not isinstance(raw_joints, list) or not raw_joints:
        raise ModelError(f"{where}: 'joints' must be a non-empty list of names")
    raw_mid = data.get("midpoints", {})
    raw_segments = data.get("segments")
    count = len(raw_joints) + (len(raw_mid) if isinstance(raw_mid, dict) else 0)
    if count > MAX_JOINTS:
        raise ModelError(f"{where}: {count:,} joints (with midpoints); a model may have at most {MAX_JOINTS:,}")
    if isinstance(raw_segments, list) and len(raw_segments) > MAX_SEGMENTS:
        raise ModelError(f"{where}: {len(raw_segments):,} segments; a model may have at most {MAX_SEGMENTS:,}")
    observed: list[str] = []
    for item in raw_joints:
        joint = _name(item, "a joint name", where)
        if joint in observed:
            raise ModelError(f"{where}: duplicate joint '{joint}'")
        observed.append(joint)

    if not isinstance(raw_mid, dict):
        raise ModelError(f"{where}: 'midpoints' must be an object {{joint: [a, b]}}")
    midpoints: dict[str, tuple[str, str]] = {}
    for mid, pair in raw_mid.items():
        if mid in observed:
            raise ModelError(f"{where}: duplicate joint '{mid}' (listed in joints and midpoints)")
        midpoints[mid] = _pair(pair, f"midpoint '{mid}'", where)
    everything = set(observed) | set(midpoints)
    for mid, (p, q) in midpoints.items():
        for end in (p, q):
            if end not in everything:
                raise ModelError(f"{where}: midpoint '{mid}' refers to unknown joint '{end}'")
        if p == q or mid in (p, q):
            raise ModelError(f"{where}: midpoint '{mid}' needs two different other joints")
    _check_midpoint_cycles(midpoints, where)

    if not isinstance(raw_segments, list) or not raw_segments:
        raise ModelError(f"{where}: 'segments' must be a non-empty list")
    segments: list[Segment] = []
    names: set[str] = set()
    for k, item in enumerate(raw_segments):
        if not isinstance(item, dict):
            raise ModelError(f"{where}: segment #{k + 1} must be an object")
        seg_name = _name(item.get("name"), f"segment #{k + 1} 'name'", where)
        if seg_name in names:
            raise ModelError(f"{where}: duplicate segment '{seg_name}'")
        names.add(seg_name)
        a, b = _pair(item.get("joints"), f"segment '{seg_name}' 'joints'", where)
        for end in (a, b):
            if end not in everything:
                raise ModelError(f"{where}: segment '{seg_name}' refers to unknown joint '{end}'")
        if a == b:
            raise ModelError(f"{where}: segment '{seg_name}' joins '{a}' to itself")
        closing = item.get("closing", False)
        if not isinstance(closing, bool):
            raise ModelError(f"{where}: segment '{seg_name}' 'closing' must be true or false")
        length = jsonio.finite_number(item.get("length"), f"{where}: segment '{seg_name}' length", ModelError)
        if length < 0 or (length == 0 and not closing):
            raise ModelError(f"{where}: segment '{seg_name}' length must be positive, got {length!r}"
                             + ("" if closing else " (only a closing segment may have length 0)"))
        if length and not MIN_LENGTH <= length <= MAX_LENGTH:
            raise ModelError(f"{where}: segment '{seg_name}' length {length:g} is outside {MIN_LENGTH:g} to "
                             f"{MAX_LENGTH:g} (relative units: choose a unit that keeps the lengths in range)")
        scale = item.get("scale", True)
        if not isinstance(scale, bool):
            raise ModelError(f"{where}: segment '{seg_name}' 'scale' must be true or false")
        segments.append(Segment(seg_name, a, b, float(length), closing, scale))

    root = data.get("root", observed[0])
    root = _name(root, "'root'", where)
    if root not in everything:
        raise ModelError(f"{where}: root '{root}' is not a joint")

    height = data.get("height")
    if height is not None:
        height = jsonio.finite_number(height, f"{where}: 'height'", ModelError)
        if not MIN_LENGTH <= height <= MAX_LENGTH:
            raise ModelError(f"{where}: 'height' must be a positive number from {MIN_LENGTH:g} to "
                             f"{MAX_LENGTH:g}, got {height!r}")

    _check_topology(observed, midpoints, segments, root, where)
    prior = _parse_prior(data["prior"], everything, segments, where) if "prior" in data else None
    return dict(name=name, observed=tuple(observed), midpoints=midpoints, segments=tuple(segments),
                root=root, height=height, source=str(data.get("source", "")),
                description=str(data.get("description", "")), prior=prior)


def _check_midpoint_cycles(midpoints: Mapping[str, tuple[str, str]], where: str) -> None:
    state: dict[str, int] = {}

    def visit(name: str, path: list[str]) -> None:
        if name not in midpoints:
            return
        if state.get(name) == 1:
            raise ModelError(f"{where}: midpoints defined in a circle: {' -> '.join(path + [name])}")
        if state.get(name) == 2:
            return
        state[name] = 1
        for end in midpoints[name]:
            visit(end, path + [name])
        state[name] = 2

    for mid in midpoints:
        visit(mid, [])


class _Echelon:
    """Sparse rows in echelon form (exact fractions), pivot = a row's highest column: the rank of
    the depth equations of a model of any size in about linear time (a skeleton's rows have two
    or three entries), where a dense rank per segment took minutes for 1,000 joints."""

    def __init__(self) -> None:
        self.rows: dict[int, dict[int, Fraction]] = {}

    def reduce(self, row: dict[int, Fraction]) -> dict[int, Fraction]:
        row = {c: v for c, v in row.items() if v}
        while row:
            pivot = max(row)
            basis = self.rows.get(pivot)
            if basis is None:
                return row
            factor = row[pivot]
            for c, v in basis.items():
                value = row.get(c, Fraction(0)) - factor * v
                if value:
                    row[c] = value
                else:
                    row.pop(c, None)
        return row

    def add(self, row: dict[int, Fraction]) -> bool:
        """Add ``row``; False when it depends on the rows already there."""
        left = self.reduce(row)
        if not left:
            return False
        pivot = max(left)
        self.rows[pivot] = {c: v / left[pivot] for c, v in left.items()}
        return True


def _check_topology(observed: Sequence[str], midpoints: Mapping[str, tuple[str, str]],
                    segments: Sequence[Segment], root: str, where: str) -> None:
    """Every joint's depth must follow from the tree segments exactly once."""
    joints = list(observed) + list(midpoints)
    index = {name: i for i, name in enumerate(joints)}
    one, half = Fraction(1), Fraction(1, 2)

    def row(pairs: Sequence[tuple[str, Fraction]]) -> dict[int, Fraction]:
        r: dict[int, Fraction] = {}
        for joint, weight in pairs:
            r[index[joint]] = r.get(index[joint], Fraction(0)) + weight
        return r

    rows = _Echelon()
    rows.add(row([(root, one)]))
    for m, (p, q) in midpoints.items():
        rows.add(row([(m, one), (p, -half), (q, -half)]))
    for seg in segments:
        if seg.closing:
            continue
        if not rows.add(row([(seg.b, one), (seg.a, -one)])):
            raise ModelError(
                f"{where}: segment '{seg.name}' ({seg.a}–{seg.b}) closes a loop; "
                "declare it \"closing\": true")
    if len(rows.rows) < len(joints):
        # a joint's depth is fixed exactly when its unit row is in the span of the equations
        loose = [name for name in joints if rows.reduce({index[name]: one})]
        raise ModelError(f"{where}: joint(s) {', '.join(map(repr, loose))} not connected to the "
                         f"skeleton through non-closing segments")


def _direction(value: Any, what: str, where: str) -> str:
    if value not in TORSO_DIRECTIONS:
        raise ModelError(f"{where}: {what} must be one of {', '.join(TORSO_DIRECTIONS)}, got {value!r}")
    return value


def _positive(value: Any, what: str, where: str, default: float | None = None) -> float:
    if value is None and default is not None:
        return default
    number = jsonio.finite_number(value, f"{where}: {what}", ModelError)
    if number < 0:
        raise ModelError(f"{where}: {what} must be a non-negative number, got {value!r}")
    return number


def _parse_prior(raw: Any, joints: set[str], segments: Sequence[Segment], where: str) -> Prior:
    where = f"{where} prior"
    if not isinstance(raw, dict):
        raise ModelError(f"{where}: must be an object")
    seg_names = {s.name for s in segments}

    def seg(value: Any, what: str) -> str:
        name = _name(value, what, where)
        if name not in seg_names:
            raise ModelError(f"{where}: {what} names unknown segment '{name}'")
        return name

    torso = raw.get("torso")
    if not isinstance(torso, dict):
        raise ModelError(f"{where}: 'torso' must be an object with 'up' and 'left'")
    up = _pair(torso.get("up"), "torso 'up'", where)
    left_raw = torso.get("left")
    if not isinstance(left_raw, list) or not left_raw:
        raise ModelError(f"{where}: torso 'left' must be a list of [right_joint, left_joint] pairs")
    left = tuple(_pair(p, "torso 'left'", where) for p in left_raw)
    for joint in list(up) + [j for p in left for j in p]:
        if joint not in joints:
            raise ModelError(f"{where}: torso refers to unknown joint '{joint}'")
    for a, b in (up,) + left:
        if a == b:
            raise ModelError(f"{where}: torso pair ['{a}', '{b}'] needs two different joints")

    def items(key: str) -> list[dict]:
        value = raw.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ModelError(f"{where}: '{key}' must be a list of objects")
        return value

    by_name = {s.name: s for s in segments}
    hinges = []
    for item in items("hinges"):
        parent = seg(item.get("parent"), "hinge 'parent'")
        child = seg(item.get("child"), "hinge 'child'")
        if not {by_name[parent].a, by_name[parent].b} & {by_name[child].a, by_name[child].b}:
            raise ModelError(f"{where}: hinge segments '{parent}' and '{child}' share no joint")
        hinges.append(Hinge(parent, child, _direction(item.get("bend"), "hinge 'bend'", where),
                            _direction(item.get("rest", "down"), "hinge 'rest'", where),
                            _positive(item.get("weight"), "hinge 'weight'", where, 1.0),
                            _positive(item.get("tolerance_deg"), "hinge 'tolerance_deg'", where, 0.0)))
    limits = []
    for item in items("limits"):
        limits.append(Limit(seg(item.get("segment"), "limit 'segment'"),
                            _direction(item.get("toward"), "limit 'toward'", where),
                            _positive(item.get("max_deg"), "limit 'max_deg'", where),
                            _positive(item.get("weight"), "limit 'weight'", where, 1.0)))
    twists = []
    for item in items("twists"):
        max_deg = _positive(item.get("max_deg"), "twist 'max_deg'", where)
        weight = _positive(item.get("weight"), "twist 'weight'", where, 1.0)
        if "joints" in item:      # two lines given by their joints: [[a, b], [c, d]]
            pairs = item["joints"]
            if not isinstance(pairs, list) or len(pairs) != 2:
                raise ModelError(f"{where}: twist 'joints' must be two [joint, joint] lines")
            lines = tuple(_pair(pair, "twist 'joints' line", where) for pair in pairs)
            for name in (n for line in lines for n in line):
                if name not in joints:
                    raise ModelError(f"{where}: twist 'joints' names unknown joint '{name}'")
            twists.append(Twist("-".join(lines[0]), "-".join(lines[1]), max_deg, weight, lines))  # type: ignore[arg-type]
            continue
        first, second = _pair(item.get("segments"), "twist 'segments'", where)
        twists.append(Twist(seg(first, "twist segment"), seg(second, "twist segment"), max_deg, weight))
    aligns = []
    for item in items("aligns"):
        parent, child = seg(item.get("parent"), "align 'parent'"), seg(item.get("child"), "align 'child'")
        aligns.append(Align(parent, child, _positive(item.get("weight"), "align 'weight'", where, 1.0)))
    rest = {}
    raw_rest = raw.get("rest", {})
    if not isinstance(raw_rest, dict):
        raise ModelError(f"{where}: 'rest' must be an object {{segment: direction}}")
    for name, direction in raw_rest.items():
        rest[seg(name, "rest segment")] = _direction(direction, f"rest direction of '{name}'", where)
    view = raw.get("view", {"lower_end_farther": 0.0})
    if not isinstance(view, dict) or set(view) - {"lower_end_farther"}:
        raise ModelError(f"{where}: 'view' must be {{\"lower_end_farther\": weight}}")
    view_weight = _positive(view.get("lower_end_farther"), "view 'lower_end_farther'", where, 0.0)
    unknown = sorted(set(raw) - {"torso", "hinges", "limits", "twists", "aligns", "rest", "view", "learned"})
    if unknown:
        raise ModelError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}")
    learned = _parse_learned(raw["learned"], joints, where) if "learned" in raw else None
    return Prior(up, left, tuple(hinges), tuple(limits), tuple(twists), rest, view_weight, learned, tuple(aligns))


def _parse_learned(raw: Any, joints: set[str], where: str) -> Learned:
    """``{"network": name, "joints": {canonical joint: model joint}}``; unnamed canonical joints
    default to the model's joint of the same name."""
    where = f"{where} 'learned'"
    if not isinstance(raw, dict) or set(raw) - {"network", "joints"}:
        raise ModelError(f"{where}: must be {{\"network\": name, \"joints\": {{canonical: joint}}}}")
    network = _name(raw.get("network"), "'network'", where)
    if not network.isidentifier():
        raise ModelError(f"{where}: 'network' must be a plain name like 'human12', got {network!r}")
    given = raw.get("joints", {})
    if not isinstance(given, dict):
        raise ModelError(f"{where}: 'joints' must be an object {{canonical joint: model joint}}")
    for key in given:
        if key not in LEARNED_JOINTS:
            raise ModelError(f"{where}: '{key}' is not a canonical joint (one of {', '.join(LEARNED_JOINTS)})")
    pairs = []
    for canonical in LEARNED_JOINTS:
        joint = given.get(canonical, canonical if canonical in joints else None)
        if joint is None:
            if canonical in LEARNED_JOINTS[:12]:
                raise ModelError(f"{where}: canonical joint '{canonical}' has no joint of the model; "
                                 f"name one in 'joints'")
            continue
        joint = _name(joint, f"joint for '{canonical}'", where)
        if joint not in joints:
            raise ModelError(f"{where}: canonical joint '{canonical}' names unknown joint '{joint}'")
        pairs.append((canonical, joint))
    mapped = [j for _, j in pairs]
    if len(set(mapped)) != len(mapped):
        raise ModelError(f"{where}: a model joint stands for two canonical joints")
    return Learned(network, tuple(pairs))


def prior_to_dict(prior: Prior) -> dict[str, Any]:
    data: dict[str, Any] = {"torso": {"up": list(prior.up), "left": [list(p) for p in prior.left]}}
    if prior.hinges:
        data["hinges"] = [{"parent": h.parent, "child": h.child, "bend": h.bend, "rest": h.rest,
                           "weight": h.weight, **({"tolerance_deg": h.tolerance_deg} if h.tolerance_deg else {})}
                          for h in prior.hinges]
    if prior.limits:
        data["limits"] = [{"segment": l.segment, "toward": l.toward, "max_deg": l.max_deg,
                           "weight": l.weight} for l in prior.limits]
    if prior.twists:
        data["twists"] = [{**({"joints": [list(t.lines[0]), list(t.lines[1])]} if t.lines else
                              {"segments": [t.first, t.second]}), "max_deg": t.max_deg,
                           "weight": t.weight} for t in prior.twists]
    if prior.aligns:
        data["aligns"] = [{"parent": a.parent, "child": a.child, "weight": a.weight} for a in prior.aligns]
    if prior.rest:
        data["rest"] = dict(prior.rest)
    if prior.view:
        data["view"] = {"lower_end_farther": prior.view}
    if prior.learned is not None:
        data["learned"] = {"network": prior.learned.network,
                           "joints": {c: j for c, j in prior.learned.joints if c != j}}
    return data


def to_dict(model: Any) -> dict[str, Any]:
    """A model as its JSON object (the inverse of :func:`parse_fields`)."""
    data: dict[str, Any] = {"name": model.name}
    if model.description:
        data["description"] = model.description
    if model.source:
        data["source"] = model.source
    data["joints"] = list(model.observed)
    if model.midpoints:
        data["midpoints"] = {k: list(v) for k, v in model.midpoints.items()}
    data["root"] = model.root
    data["segments"] = []
    for seg in model.segments:
        item: dict[str, Any] = {"name": seg.name, "joints": [seg.a, seg.b], "length": seg.length}
        if seg.closing:
            item["closing"] = True
        if not seg.scale:
            item["scale"] = False
        data["segments"].append(item)
    if model.height is not None:
        data["height"] = model.height
    if model.prior is not None:
        data["prior"] = prior_to_dict(model.prior)
    return data
