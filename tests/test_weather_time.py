"""A weather file read between its time steps (:func:`dispersion.weather.read_profile`; issue 19,
item 6): linear in time, with the weights the right way round.

The reader interpolates each field on each pressure level bilinearly in space and linearly in
time, and converts geopotential to height after (its Notes): so at a fraction f of the way from
step k to step k + 1 the wind components, the temperature and the geopotential height are
(1 - f) x_k + f x_(k+1) of the profiles read on the steps themselves, exactly but for rounding,
while the geometric height is that of the interpolated geopotential (it is not linear in it).
Halfway (f = 0.5) cannot tell the weights from their reverse; a quarter of the way can.

The file is tests/data/weather/euroc_2023_all_windows.nc (ERA5, hourly, 37 pressure levels,
the older NetCDF3 layout; see tests/test_weather.py), read at EuRoC's pad at Ponte de Sor,
which lies between four grid points.
"""

from pathlib import Path

import numpy as np
import pytest

from dispersion import weather

from conftest_post import PONTE_DE_SOR

EUROC23 = Path(__file__).resolve().parent / "data" / "weather" / "euroc_2023_all_windows.nc"

#: the quantities linear in time: Profile attribute -> unit
LINEAR = {"east_mps": "m/s", "north_mps": "m/s", "temperature_k": "K",
          "geopotential_height_m": "m"}


@pytest.mark.parametrize("when, before, after, f", [
    ("2023-10-13T12:15Z", "2023-10-13T12:00Z", "2023-10-13T13:00Z", 0.25),
    ("2023-10-15T17:45Z", "2023-10-15T17:00Z", "2023-10-15T18:00Z", 0.75),
])
def test_between_two_hours_the_profile_is_their_weighted_mean(when, before, after, f):
    """At HH:15 the profile is 0.75 profile(HH:00) + 0.25 profile(HH+1:00) (at HH:45 the
    reverse) in u, v [m/s], T [K] and geopotential height [m], level by level, and its
    recorded time steps carry those weights; its geometric heights [m] are
    :func:`~dispersion.weather.geometric_from_geopotential_height` of the interpolated
    geopotential heights.

    Tolerance: rounding. The reader sums over time and the four grid points at once, this test
    over the grid points first and then over time: the two differ by a few units in the last
    place of the larger of the two steps' values (observed at most 3; allowed 8). Reversed
    time weights are off by |1 - 2 f| |x_(k+1) - x_k|, here up to 2.2 m/s, 1.1 K and 22 m.
    """
    lat, lon, elevation = PONTE_DE_SOR
    p0, p1, p = (weather.read_profile(EUROC23, lat, lon, elevation, t)
                 for t in (before, after, when))
    # the same 37 levels in the same order at all three instants, so levels compare one to one
    assert p.pressure_pa.size == 37
    np.testing.assert_array_equal(p.pressure_pa, p0.pressure_pa)
    np.testing.assert_array_equal(p.pressure_pa, p1.pressure_pa)
    for name, unit in LINEAR.items():
        x0, x1, x = getattr(p0, name), getattr(p1, name), getattr(p, name)
        # the hour changes them by far more than rounding, so the weights' order matters
        assert np.max(np.abs(x1 - x0)) > 1.0, name
        rounding = 8.0 * np.spacing(np.maximum(np.abs(x0), np.abs(x1)))
        error = np.abs(x - ((1.0 - f) * x0 + f * x1))
        assert np.all(error <= rounding), (f"{name}: off by up to {np.max(error):.3g} {unit}, "
                                           f"rounding allows {np.max(rounding):.3g}")
    np.testing.assert_allclose(
        p.height_msl_m, weather.geometric_from_geopotential_height(p.geopotential_height_m, lat),
        rtol=1e-15, atol=0)
    # and the manifest records the weights flown
    assert p.time_steps == (
        {"time": weather.format_time(weather.parse_time(before)), "weight": 1.0 - f},
        {"time": weather.format_time(weather.parse_time(after)), "weight": f})
