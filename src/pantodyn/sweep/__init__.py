"""Parameter sweeps on Dask: many runs of one model, a few config values apart.

A sweep is a base config (preset name, TOML file or :class:`~pantodyn.config.ModelConfig`),
fixed overrides (``--set``) and swept parameters, each a dotted config key with a list of
values. The cases are every combination of the lists (Cartesian product) or, with ``zip``, the
lists taken side by side. A case is the override list ``[*fixed, "key=value", ...]``; one Dask
task per case loads the config from the base and those overrides, calls
:func:`pantodyn.simulation.simulate` (exactly what a direct ``simulate(load_config(base,
overrides))`` does) and writes its own files the moment it finishes::

    DIR/sweep.json                     the sweep: base, overrides, parameters, case ids
    DIR/base.toml                      a copy of the base TOML file (when the base is a file)
    DIR/cases/<case_id>/result.nc      the run (pantodyn.results; config and version inside)
    DIR/cases/<case_id>/case.json      parameters, overrides, status, error, statistics, wall time
    DIR/results.csv, results.parquet   one row per finished case, rewritten after each one
    DIR/plots/<key>.png                each statistic against each swept parameter

Every file is written atomically (a temporary file in the same folder, then ``os.replace``), so
a crash or Ctrl-C loses only the cases still running, and running the same sweep again skips
every case whose ``case.json`` says it finished (resume).

A case id is readable and stable: the swept values, then 8 hex digits of the SHA-256 of the
case's validated config without ``meta`` and ``sources``, e.g.
``static_uplift_force120_speed_kmh250-1f3a9c0b``. It does not depend on where the case sits in
the grid, so a grown grid keeps the cases already run; and any change of the model (the base
file, a ``--set``, a swept value) gives a new id, so a result is never reused for another model.
A new pantodyn version does not change the ids (``case.json`` records the version).

Config errors (an unknown key, a value the schema rejects, lists of unequal length with
``zip``) are raised as :class:`~pantodyn.config.ConfigError` before anything runs. What only a
run can tell (a speed at or above the wave speed, a time step too coarse for the mesh, a line
that cannot hang, a numerical blow-up) fails that case alone: it is recorded with its message
and the others go on.

The package: :mod:`~pantodyn.sweep.params` (the ``--param`` keys and values),
:mod:`~pantodyn.sweep.plan` (the cases, their ids, :func:`plan_sweep`),
:mod:`~pantodyn.sweep.run` (the Dask task, the cluster, :func:`run_sweep`),
:mod:`~pantodyn.sweep.storage` (the files above) and :mod:`~pantodyn.sweep.plots`.
"""

# the package's names, from the modules that define them; "X as X": importable from here as
# before, but (as before) not in __all__
from .params import ALIASES, parse_param, parse_values, toml_value
from .params import RANGE_DIGITS as RANGE_DIGITS
from .params import canonical_key as canonical_key
from .params import check_key as check_key
from .plan import Case, SweepPlan, plan_sweep
from .plan import make_case_id as make_case_id
from .plan import model_hash as model_hash
from .plan import short_names as short_names
from .run import dask_client, run_case, run_sweep
from .run import default_workers as default_workers
from .storage import BASE_FILE as BASE_FILE
from .storage import CASE_FILE as CASE_FILE
from .storage import CASES_DIR as CASES_DIR
from .storage import PLOTS_DIR as PLOTS_DIR
from .storage import RESULT_FILE as RESULT_FILE
from .storage import STATISTICS, read_case
from .storage import STATUS_FAILED as STATUS_FAILED
from .storage import STATUS_OK as STATUS_OK
from .storage import SWEEP_FILE as SWEEP_FILE
from .storage import TABLE_CSV as TABLE_CSV
from .storage import TABLE_PARQUET as TABLE_PARQUET

__all__ = [
    "ALIASES",
    "STATISTICS",
    "Case",
    "SweepPlan",
    "dask_client",
    "parse_param",
    "parse_values",
    "plan_sweep",
    "read_case",
    "run_case",
    "run_sweep",
    "toml_value",
]
