"""The certificate of SPEC.md section 4: :class:`PropertyReport` and its :class:`PropertyEntry`."""
from __future__ import annotations

import html
import math
from dataclasses import dataclass, field

import numpy as np

from kinedyn.errors import ArgumentError

__all__ = ["PropertyEntry", "PropertyReport", "METHODS", "Holds", "VERDICTS"]

METHODS = ("exact", "bound", "sampled")
VERDICTS = ("proved", "sampled", "unproved")


class Holds(str):
    """Whether a property holds: ``"proved"`` (a rigorous bound or an exact identity
    establishes it on the whole domain), ``"sampled"`` (it held at every sample, nothing
    proves it) or ``"unproved"`` (a sample refutes it, or it could not be checked:
    :attr:`PropertyEntry.fails` and ``checked`` tell which).

    A ``str`` (it compares, prints and serialises as its word) whose truth value means
    "not refuted": ``bool(Holds("sampled"))`` is True, ``bool(Holds("unproved"))`` False,
    so ``if entry.holds:`` keeps working. Compare with the words to ask for a proof:
    ``entry.holds == "proved"``.
    """

    def __new__(cls, value):
        if isinstance(value, Holds):
            return value
        if isinstance(value, (bool, np.bool_)):
            # (an old bare bool: a yes proves nothing, so it is "sampled" at best)
            value = "sampled" if value else "unproved"
        if value not in VERDICTS:
            raise ArgumentError("holds", value, f"must be one of {', '.join(VERDICTS)} "
                                "(or a bool: True reads as 'sampled')")
        return super().__new__(cls, value)

    def __bool__(self) -> bool:
        return self != "unproved"

    @property
    def proved(self) -> bool:
        return self == "proved"

    @classmethod
    def weakest(cls, verdicts) -> "Holds":
        """The weakest of ``verdicts`` (``"unproved"`` < ``"sampled"`` < ``"proved"``)."""
        vs = [cls(v) for v in verdicts]
        return cls(min(vs, key=lambda v: -VERDICTS.index(v)) if vs else "proved")


def _float(v):
    return None if v is None else float(v)


def _num(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return f"{v:.6g}"


@dataclass(frozen=True)
class PropertyEntry:
    """One property of SPEC.md section 4, certified.

    Attributes:
        number: the property's number in SPEC.md (1 to 6).
        name: what it says, in words.
        holds: a :class:`Holds`: ``"proved"`` (a rigorous bound or an exact identity shows
            it on the whole domain), ``"sampled"`` (true at every sample, not proved) or
            ``"unproved"`` (refuted by a sample, or not checked); ``bool(holds)`` is
            False for ``"unproved"`` only. A bool given here is read as ``"sampled"`` /
            ``"unproved"``.
        method: ``"exact"``, ``"bound"`` (a rigorous bound over the joint space) or
            ``"sampled"`` (checked on samples only), the strongest that applies.
        estimate: constant name → value found by sampling plus local refinement, or None
            for a constant that is not available (see ``unavailable``).
        bound: constant name → rigorous bound (upper for maxima, lower for ``alpha`` and
            ``min_eigenvalue``), or None when no rigorous bound was computed (a value None:
            not available for that constant).
        worst: constant name → ``{"q": [...], "value": v}``, the worst case found
            (``"qd"`` too for the residuals that depend on the velocity).
        note: how the numbers were obtained, and what is left out.
        checked: False when the property could not be checked at all (then ``holds`` is
            False and the note says why).
        unavailable: constant name → why it has no value (for instance ``alpha`` when ``M``
            is singular: no ``alpha > 0`` exists); its estimate and bound are None.
    """

    number: int
    name: str
    holds: bool
    method: str
    estimate: dict
    bound: dict | None
    worst: dict
    note: str = ""
    checked: bool = True
    unavailable: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "holds", Holds(self.holds))

    @property
    def fails(self) -> bool:
        """True when the property was checked and a sample (or a bound) refutes it."""
        return bool(self.checked) and not self.holds

    def to_dict(self) -> dict:
        """A JSON-serializable dict of the entry (``holds`` its word, ``fails`` a bool)."""
        return {"number": self.number, "name": self.name, "holds": str(self.holds),
                "fails": self.fails,
                "method": self.method, "checked": bool(self.checked),
                "estimate": {k: _float(v) for k, v in self.estimate.items()},
                "bound": None if self.bound is None else
                {k: _float(v) for k, v in self.bound.items()},
                "worst": {k: {kk: (float(vv) if kk == "value" else [float(x) for x in vv])
                              for kk, vv in w.items()} for k, w in self.worst.items()},
                "note": self.note, "unavailable": dict(self.unavailable)}

    @classmethod
    def from_dict(cls, d: dict) -> "PropertyEntry":
        return cls(int(d["number"]), d["name"], Holds(d["holds"]), d["method"],
                   dict(d["estimate"]), None if d["bound"] is None else dict(d["bound"]),
                   {k: dict(v) for k, v in d["worst"].items()}, d.get("note", ""),
                   bool(d.get("checked", True)), dict(d.get("unavailable", {})))

    def rows(self) -> list[list[str]]:
        """Table rows: property, holds, constant, estimate, bound, gap, method, worst q."""
        out = []
        keys = list(self.estimate) or ["-"]
        for i, k in enumerate(keys):
            est = self.estimate.get(k)
            bnd = None if self.bound is None else self.bound.get(k)
            gap = "-"
            if k in self.unavailable:
                est = bnd = "n/a"
            elif est is not None and bnd is not None and est != 0 and math.isfinite(bnd):
                gap = f"{abs(bnd - est) / abs(est) * 100:.2g} %"
            w = self.worst.get(k)
            wq = "-" if w is None else "[" + ", ".join(f"{x:.3f}" for x in w["q"]) + "]"
            head = f"{self.number}. {self.name}" if i == 0 else ""
            holds = (str(self.holds) if self.holds else
                     ("NOT CHECKED" if not self.checked else "NO")) if i == 0 else ""
            out.append([head, holds, k, _num(est), _num(bnd), gap,
                        self.method if i == 0 else "", wq])
        return out


@dataclass(frozen=True)
class PropertyReport:
    """The certificate of a robot's dynamic model (SPEC.md section 4), from :func:`certify`.

    Attributes:
        robot: the robot's name.
        n: its number of joints.
        joints: the joint kinds, ``"R"``/``"P"`` per joint.
        properties: the six :class:`PropertyEntry`, in SPEC.md's order.
        samples: the number of sampled configurations.
        seed: the seed of the samples (the one drawn when None was given).
        seconds: wall time of the certification [s].
        notes: how the rigorous bounds were obtained, and the domain of the suprema.
        domain: ``"limits"`` (the constants are suprema over the joint-limit box) or
            ``"torus"`` (over one turn of every revolute joint).
        box: ``((lo, hi), ...)`` per joint, the box the samples and bounds covered [rad or m].
    """

    robot: str
    n: int
    joints: str
    properties: tuple
    samples: int
    seed: int
    seconds: float = 0.0
    notes: tuple = field(default_factory=tuple)
    domain: str = "torus"
    box: tuple = field(default_factory=tuple)

    @property
    def holds(self) -> Holds:
        """The weakest verdict of the entries: ``"proved"`` when every property is proved,
        ``"unproved"`` when one is refuted or unchecked, else ``"sampled"`` (truthy unless
        ``"unproved"``)."""
        return Holds.weakest(p.holds for p in self.properties)

    @property
    def success(self) -> bool:
        return bool(self.holds)

    def __getitem__(self, number: int) -> PropertyEntry:
        """The entry of property ``number`` (1 to 6, SPEC.md's numbering, not a position)."""
        if not isinstance(number, bool):
            for p in self.properties:
                if p.number == number:
                    return p
        have = ", ".join(str(p.number) for p in self.properties)
        raise KeyError(f"no property {number!r}: the report is indexed by property number "
                       f"({have}); iterate with `for entry in report`")

    def __iter__(self):
        """The entries in SPEC.md's order (property 1 first)."""
        return iter(self.properties)

    def __len__(self) -> int:
        return len(self.properties)

    def __contains__(self, item) -> bool:
        """``3 in report`` (a property number, as ``report[3]`` takes) or ``entry in
        report``."""
        if isinstance(item, PropertyEntry):
            return item in self.properties
        if isinstance(item, bool):
            return False
        return any(p.number == item for p in self.properties)

    def to_dict(self) -> dict:
        """``{"robot": ..., "properties": [entry, ...], ...}``, JSON-serializable."""
        return {"robot": self.robot, "n": self.n, "joints": self.joints,
                "samples": self.samples, "seed": self.seed, "seconds": float(self.seconds),
                "holds": str(self.holds), "domain": self.domain,
                "box": [[float(a), float(b)] for a, b in self.box], "notes": list(self.notes),
                "properties": [p.to_dict() for p in self.properties]}

    @classmethod
    def from_dict(cls, d: dict) -> "PropertyReport":
        """The report of :meth:`to_dict` (for instance read back from JSON)."""
        return cls(d["robot"], int(d["n"]), d["joints"],
                   tuple(PropertyEntry.from_dict(p) for p in d["properties"]),
                   int(d["samples"]), int(d["seed"]), float(d.get("seconds", 0.0)),
                   tuple(d.get("notes", ())), d.get("domain", "torus"),
                   tuple((float(a), float(b)) for a, b in d.get("box", ())))

    _HEAD = ["property", "holds", "constant", "estimate", "bound", "gap", "method", "worst q"]

    def __str__(self) -> str:
        rows = [r for p in self.properties for r in p.rows()]
        w = [max(len(self._HEAD[i]), *(len(r[i]) for r in rows)) for i in range(len(self._HEAD))]
        def line(cells):
            return "  ".join(c.ljust(w[i]) for i, c in enumerate(cells)).rstrip()

        out = [f"{self.robot} ({self.n} DoF, {self.joints}): properties of SPEC.md section 4, "
               f"{self.samples} samples, seed {self.seed}, {self.seconds:.1f} s, "
               f"{self._where()}; holds: {self.holds}",
               line(self._HEAD), line(["-" * x for x in w])]
        out += [line(r) for r in rows]
        out += [f"note {p.number}: {p.note}" for p in self.properties if p.note]
        out += [f"* {s}" for s in self.notes]
        return "\n".join(out)

    __repr__ = __str__

    def _where(self) -> str:
        return ("over the joint-limit box" if self.domain == "limits" else "over the torus") \
            + " (domain=" + repr(self.domain) + ")"

    def _repr_html_(self) -> str:
        e = html.escape
        head = "".join(f"<th>{e(h)}</th>" for h in self._HEAD)
        body = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>"
                       for p in self.properties for r in p.rows())
        notes = "".join(f"<li>{e(f'{p.number}: {p.note}')}</li>" for p in self.properties
                        if p.note)
        notes += "".join(f"<li>{e(s)}</li>" for s in self.notes)
        return (f"<p><b>{e(self.robot)}</b> ({self.n} DoF, {e(self.joints)}): "
                f"{self.samples} samples, seed {self.seed}, {self.seconds:.1f} s, "
                f"{e(self._where())}; holds: {e(str(self.holds))}</p>"
                f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
                f"<ul>{notes}</ul>")
