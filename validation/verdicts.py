"""What each check of the suite means for the verdict: a prediction, a measurement beside its
diagnosis, or one of the paper's claims.

- A **prediction** is what the theory says for a well-posed problem: a benchmark within its
  tolerance, a convergence rate, a symmetry. Its failure means a defect, and the suite exits 1.
- A **measurement** is a comparison whose continuum problem is ill-posed on these grids (point
  supports, unresolved boundary layers, a second stable equilibrium) or that measures the
  machine rather than the theory (a timing). It is reported with the diagnosis that explains it,
  and it is one only while the diagnosis's **control** holds: a check of the suite that measures
  the cause (the flag held along its pole instead of by two point pins; the same comparison with
  the bending length resolved). A control that is missing or fails leaves the items predictions.
- A **claim** is one of the paper's own statements (phi raises the mean curvature while K stays;
  the paper's borders break the square's symmetry): reproduced or not, it is a finding about the
  paper's scheme or model, reported in its own section; it does not set the exit status.

Diagnoses are written before the verdicts are drawn, from the measurements of issues 4-18, and
match checks by name; :func:`classify` applies them to any list of checks (also to a stored
results.json, so ``--report-only`` gives the same verdicts).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["Diagnosis", "DIAGNOSES", "CLAIMS", "classify", "Verdict"]


@dataclass(frozen=True)
class Diagnosis:
    """Checks (``items``: a regular expression on their names) that are measurements because of
    ``cause``, as shown by the control checks (``control``: a regular expression); ``control_text``
    says what the control measures."""

    key: str
    items: str
    cause: str
    control: str
    control_text: str

    def matches(self, name):
        return re.search(self.items, name) is not None

    def controls(self, checks, item=None):
        """The control checks among ``checks``; for an ``item`` of one discretisation variant
        (``fd:paper`` ...), the controls of that variant when the controls name variants."""
        found = [c for c in checks if re.search(self.control, c.name) and not self.matches(c.name)]
        variant = _variant(item) if item is not None else None
        if variant is not None and any(_variant(c.name) for c in found):
            found = [c for c in found if _variant(c.name) == variant]
        return found


def _variant(name):
    match = re.search(r" (fd:[a-z-]+)", name)
    return match.group(1) if match else None


_RATE = r"(interior|interior rms|bulk) rate"
DIAGNOSES = (
    Diagnosis(
        "point pins",
        rf"^fd-(finest )?fem flag t=[^ ]+( xi=[^ ]+)? fd:[a-z-]+: {_RATE}$",
        "The flag hangs from two point pins. A point constraint on a membrane has no continuum limit (a point "
        "has zero capacity: the displacement near it grows like log(1/h)), so near the pins each discretisation "
        "converges only logarithmically, with its own constant, and the FD-FEM distance need not shrink at a "
        "power rate on these grids. Raising xi (the resolved-bending-length runs) changed nothing.",
        rf"^fd-(finest )?fem flag-pole t=[^ ]+ fd:[a-z-]+: {_RATE}$",
        "the same flag held along its whole pole (a pinned edge, everything else equal): the FD-FEM distances "
        "shrink at the predicted rate",
    ),
    Diagnosis(
        "table edge layer (round table)",
        rf"^fd-(finest )?fem tablecloth t=[^ ]+ fd:[a-z-]+: {_RATE}$",
        "Where the cloth leaves the table a bending boundary layer forms whose width, the bending length "
        "sqrt(xi / eta) = 0.17 with the paper's constants, is 1/24 to 1/6 of the spacing of these grids; the "
        "largest interior FD-FEM difference sits at the first free node beside the table edge, and the set of "
        "held nodes (a staircase disk) changes irregularly from grid to grid. The comparison is pre-asymptotic.",
        rf"^fd-(finest )?fem tablecloth t=[^ ]+ xi=[^ ]+ fd:[a-z-]+: {_RATE}$",
        "the same runs with xi raised so that the bending length is resolved: the FD-FEM distances shrink at "
        "the predicted rate",
    ),
    Diagnosis(
        "table edge layer (square table)",
        rf"^fd-(finest )?fem square-tablecloth t=[^ ]+ fd:[a-z-]+: {_RATE}$",
        "As on the round table: the bending boundary layer along the table's edges (bending length 1/24 to 1/6 "
        "of the spacing) is unresolved, and the largest interior differences sit in it.",
        rf"^fd-(finest )?fem square-tablecloth t=[^ ]+ xi=[^ ]+ fd:[a-z-]+: {_RATE}$",
        "the same runs with xi raised so that the bending length is resolved: the FD-FEM distances shrink at "
        "the predicted rate",
    ),
    Diagnosis(
        "central point support",
        rf"^fd-(finest )?fem handkerchief t=[^ ]+ fd:[a-z-]+: {_RATE}$",
        "The handkerchief is held at its centre by the scenario's box of 4 x 4 length units, which holds one node "
        "on some grids and four or sixteen on others: the support itself changes with the grid and is a point "
        "support on the coarse ones, the mechanism of the flag's point pins. (The control is the flag's: the "
        "suite has no handkerchief-specific control.)",
        rf"^fd-(finest )?fem flag-pole t=[^ ]+ fd:[a-z-]+: {_RATE}$",
        "the flag with its point pins replaced by a pinned edge: point supports, not the schemes, keep the "
        "shapes apart",
    ),
    Diagnosis(
        "point loads",
        rf"^fd-(finest )?fem (folds|creases) t=[^ ]+( early)? fd:[a-z-]+: {_RATE}$",
        "The folds and creases sheets are driven by four node forces. A concentrated force on a membrane has no "
        "continuum limit (the displacement under it grows like log(1/h)), so near the loaded nodes each "
        "discretisation's shape keeps changing with the grid, with its own constant, and the FD-FEM distance need "
        "not shrink; it does not at the first output time either, before the folds have grown (so buckling, the "
        "first hypothesis, does not explain it: measured 2026-12-17). For the paper variant a second cause adds to "
        "it at the suite's time steps, a floor of time error (the control is run with the steps quartered).",
        rf"^fd-(finest )?fem (folds|creases)-patch t=[^ ]+( early)? fd:[a-z-]+: {_RATE}$",
        "the same sheets with each force spread over a disk of radius 1.5 (PatchLoad, the same total force; time "
        "steps a quarter of the suite's): the FD-FEM distances shrink at the predicted rate, at the compared time "
        "and at the first output time",
    ),
    Diagnosis(
        "second stable drape",
        rf"^fd-(finest )?fem square-tablecloth static fd:[a-z-]+: {_RATE}$",
        "At rest the square tablecloth has more than one stable drape: the continuation that computes the rest "
        "state ends on the 61 x 61 grid in an asymmetric drape of lower potential than the symmetric one, so the "
        "distance to it need not shrink.",
        r"^(fd-(finest )?fem square-tablecloth static symmetric fd:[a-z-]+: (interior|interior rms) rate"
        r"|asymmetric rest state .*: stable, potential below the symmetric one)$",
        "the symmetric equilibria (one branch on every grid) converge at the predicted rate, and the asymmetric "
        "drape is measured to be a stable equilibrium below the symmetric one",
    ),
    Diagnosis(
        "the proxy's rim sampling",
        r"^contact tablecloth t=[^ ]+: smallest shrink of the interior distance per refinement$",
        "Measured with 2 samples per element on every grid, before the guarantee was on in the tablecloth's file "
        "(with it the proxy's samples per element are chosen per grid, 5, 4, 3, 2 on 11, 16, 21, 31 nodes). "
        "The collision proxy sampled the surface at 2 points per element, so its spacing, h / 2, and where its "
        "points fall on the table's rounded rim (radius of curvature 1.5) change from grid to grid: a flat proxy "
        "triangle dips into the rim by up to h_p^2 / (8 rho) (h_p its longest edge, sqrt 2 h / 2), 0.67 on 16 x 16 "
        "and 0.375 on 21 x 21 against dhat "
        "0.5, and the largest interior distance sits at the rim (measured 2026-12-17: to a 41 x 41 reference, "
        "1.40e-3, 4.68e-4, 5.52e-4, 1.49e-4 on 11, 16, 21, 31 nodes, the largest at 17.5 from the table's centre, "
        "its edge). It is the proxy's coarseness, not where its points fall: with 4 samples per element on every grid "
        "(the dip 4 x smaller, the points still tied to each grid) the distances to 31 x 31 were 6.88e-4, 2.11e-4, "
        "1.11e-4, shrinking at every refinement. The fitted rate still exceeds 1.",
        r"^contact tablecloth t=[^ ]+ proxy spacing [^ ]+: smallest shrink of the interior distance per refinement$",
        "the same refinement with one proxy spacing on every grid (the proxy points at the same parameters): the "
        "distance shrinks at every refinement",
    ),
    Diagnosis(
        "a timing",
        r"^cost to 1 %",
        "Wall time measures the machine and its load as much as the method (the suite shares its cores); the "
        "theory predicts the orders of convergence, which are checked as such.",
        r"^plate clamped: (fem|fd) fitted rate$",
        "the clamped plate's fitted convergence rates of FEM (order 2) and FD (order 1) that the cost ratio rests on",
    ),
)

#: the paper's claims: (key, the claim, a regular expression on the names of the checks that test it)
CLAIMS = (
    (
        "phi raises H",
        "the stretch-bend coupling phi raises the mean curvature: int |H| with phi exceeds int |H| without "
        "(folds and creases, Figures 5-6)",
        r"^phi .*int\|H\| ratio \(rises\)$",
    ),
    (
        "K stays",
        "while the Gaussian curvature stays: int |K| changes less than int |H| (the weakest reading; the paper "
        "gives no number)",
        r"^phi .*\(K stays\)$",
    ),
    (
        "paper borders break symmetry",
        "the paper's forward-difference borders break the square tablecloth's 4-fold symmetry (Figure 7)",
        r"^D4 deviation fd:paper .*\(paper: broken\)$",
    ),
    (
        "border band does not converge",
        "the paper variant's band along its ill-defined borders does not approach the FEM shape under "
        "refinement (Figure 7)",
        r"paper border band rate \(no shrink\)$",
    ),
)


@dataclass
class Verdict:
    """The checks sorted: predictions (list of Check), measurements (Check, Diagnosis) pairs,
    claims (Check, claim key) pairs, and per diagnosis its control checks and whether they all
    hold (an item moves when the controls of its own variant hold)."""

    predictions: list
    measurements: list
    claims: list
    controls: dict

    @property
    def failures(self):
        return [c for c in self.predictions if not c.passed]

    @property
    def ok(self):
        return not self.failures


def _holds(found):
    return bool(found) and all(c.passed for c in found)


def classify(checks):
    """The :class:`Verdict` of a list of checks (see the module docstring). An item moves when
    the control of its own discretisation variant holds (the FD variants differ in order and
    borders, so a control measured for one does not vouch for another)."""
    controls = {}
    for d in DIAGNOSES:
        found = d.controls(checks)
        controls[d.key] = (found, _holds(found))
    predictions, measurements, claims = [], [], []
    for c in checks:
        claim = next((key for key, _, pattern in CLAIMS if re.search(pattern, c.name)), None)
        if claim is not None:
            claims.append((c, claim))
            continue
        d = next((d for d in DIAGNOSES if d.matches(c.name) and _holds(d.controls(checks, c.name))), None)
        if d is not None:
            measurements.append((c, d))
        else:
            predictions.append(c)
    return Verdict(predictions, measurements, claims, controls)
