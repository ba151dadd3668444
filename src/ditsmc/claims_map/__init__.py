"""Where the paper's claims hold: a map over beta's scaling, zeta, the noise and c (issue 11 §7).

Each axis of the map is a sweep of the experiments machinery (:mod:`ditsmc.experiments`): one
experiment per axis and control law, built as TOML text here, checked by
:func:`ditsmc.experiments.parse_text` and the :class:`~ditsmc.experiments.Builder` exactly as a
file given to ``ditsmc sweep`` is, and run by :func:`ditsmc.experiments.run_sweep` (local
executor) into a store of its own.  ``ditsmc reproduce`` writes the stores to
``OUT/claims_map/<axis>-<law>/`` beside the experiment files ``OUT/claims_map/<axis>-<law>.toml``,
so ``ditsmc summarize OUT/claims_map/zeta-ADITSMC`` reads one, and
``ditsmc sweep OUT/claims_map/zeta-ADITSMC.toml --out DIR`` reruns it bit for bit.

The map is read back from the stores (:func:`read_map`) and judged point by point
(:func:`judge`):

* the four ordering claims of Table 2 (ADITSMC lowest MSE / IAFV, DSMC highest MSE / IAFV) by
  the rule of :func:`ditsmc.seed_stats.paired_claims` -- the Wilcoxon signed-rank test,
  one-sided, paired by replica (:data:`ditsmc.seed_stats.PAIRED_TEST`), every pair of a claim
  significant at :data:`~ditsmc.seed_stats.ALPHA` for "holds", one pair significant the other
  way for "fails" -- but over every replica: a diverged run counts as worse than any finished
  one, and "has the lowest" cannot hold for a law that diverged in any replica;
* the headline (ADITSMC's max |e| per joint after the transient <= 0.004 rad, §4.3), a bound
  on every run: "holds" when every replica finished within it, "fails" when one diverged or the
  median of max_j |e_j| - 0.004 is significantly above zero (one-sample signed-rank), otherwise
  "mixed (k of R above)";
* whether ADITSMC differs from DITSMC at all: the same test, two-sided, on their MSE and IAFV,
  and the effect beside the noise: |median paired difference| over the seed-to-seed standard
  deviation of DITSMC's metric (> 1: their runs differ by more than the noise moves one of them).

Replica r of every store has the same noise seed (``seed_scope = "replica"``, one root seed), so
runs of different stores at the same replica are paired.  A point without noise (torque and
joint-angle noise both 0) gives every replica the same run: the replicas are then one
observation, not independent ones, and the point is judged by that one deterministic run (the
sign of each difference), said so in the verdict.

Stages, as the data flows, a module each: :mod:`.definition` (:data:`AXES`, :data:`CLAIMS`,
:class:`MapSettings`) -> :mod:`.sweeps` (:func:`experiment_texts` -> :func:`run_map`, sweeps
into stores) -> :mod:`.reading` (:func:`read_map`: stores -> :class:`ClaimsMap`, each point
judged by :mod:`.verdicts`' :func:`judge` and :func:`difference`) -> :mod:`.drawing`
(:func:`draw`, figures, matplotlib imported there) and :mod:`.text` (:func:`report_section`,
Markdown); :mod:`.hook` is ``ditsmc reproduce``'s way in (:func:`swept_beside`, :func:`write`).
Every public name is importable from here.
"""

# Re-exported, not wrapped: the package's name and the module's are one object.  A module looks
# its callees up in its own namespace, so replacing a function here (a test's monkeypatch) does
# not reach its callers inside the package: replace it in the module that calls it
# (``hook.with_claims_map`` for :func:`swept_beside`, ``verdicts.paired_test`` for :func:`judge`).
from .definition import AXES, CLAIMS, REFERENCE_PERIOD, TABLE1_BETA, Axis, MapSettings
from .sweeps import GAINS_STORE, experiment_texts, load_text, run_map, sweep_steps
from .verdicts import Difference, PointData, Verdict, difference, judge
from .reading import ClaimsMap, read_map, summary_line
from .text import COVERAGE_WARN, bonferroni_changes, report_section, verdict_table
from .drawing import FIGURE_KEYS, draw
from .hook import settings_for, sibling, swept_beside, with_claims_map, write

__all__ = [
    "AXES", "CLAIMS", "FIGURE_KEYS", "GAINS_STORE", "Axis", "ClaimsMap", "Difference", "MapSettings", "PointData", "Verdict",
    "difference", "draw", "experiment_texts", "judge", "load_text", "read_map", "report_section", "run_map",
    "settings_for", "sibling", "summary_line", "sweep_steps", "swept_beside", "verdict_table", "with_claims_map", "write",
]
