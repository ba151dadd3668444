"""The fair comparison of issue 12, as a script: estimators and baselines under equal sensor,
torque noise, model and estimation bandwidth (see ``ditsmc.comparison``).

    PYTHONPATH=src python examples/compare_estimators.py            # built-in plant, ~2 min
    ditsmc compare --duration 100 --step-load                        # the same, plus the step load
    ditsmc compare --duration 100 --mujoco                           # on MuJoCo
    ditsmc compare --duration 40 --sweep 0,1e-5,1e-4,3e-4,1e-3       # the angle-noise figure
    ditsmc compare --duration 100 --velocity difference --velocity-filter 100

The estimator part is also a sweep file, ``examples/estimators.toml`` (``ditsmc sweep``);
the baselines, the sensor model's quantization and differenced velocity, the step load and
MuJoCo are here and in ``ditsmc compare``.
"""

import ditsmc
from ditsmc import comparison

sensor = ditsmc.Sensor(angle_noise_std=1e-4)  # velocity measured; velocity="difference" for encoders only
rows = comparison.tracking(duration=100.0, sensor=sensor, bandwidth=comparison.BANDWIDTH)
print(comparison.format_tracking(rows))
print()
print(comparison.format_estimators(comparison.estimator_response(sensor=sensor)))
