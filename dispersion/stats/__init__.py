"""Run statistics: the apogee distribution, landing clouds and their ellipses, the probability of
leaving the range and the verdict, the weather members' share of the spread (SPEC 3.4).

By job, from the bottom:

- :mod:`.moments`: streaming moments (Chan et al. 1979), quantiles, rank correlation;
- :mod:`.clouds`: which rockets count in a cloud, containment and three-sigma ellipses, the
  boundary in the pad's plane and the ellipses' margins to it, thinned points for maps;
- :mod:`.bounds`: the Clopper-Pearson bound on P(outside) and the go / no-go verdict;
- :mod:`.member_split`: per-member moments and the law of total variance;
- :mod:`.summary`: ``summary.json`` composed of the above, and ``dispersion check``;
- :mod:`.text`: the summary in words (``dispersion stats``).

Reading and writing the run directory itself is :mod:`dispersion.rundir`'s.
"""

from dispersion.stats.bounds import clopper_pearson_upper, verdict
from dispersion.stats.clouds import (
    CONTAINMENT_P,
    boundary_enu,
    cloud_ellipses,
    ellipse_block,
    ellipse_outline,
    pad_origin,
    points_in_polygon,
    sample_points,
)
from dispersion.stats.member_split import member_decomposition
from dispersion.stats.summary import SUMMARY_VERSION, check, read_summary, summarize, write_summary
from dispersion.stats.text import format_summary

__all__ = [
    "CONTAINMENT_P", "SUMMARY_VERSION",
    "summarize", "write_summary", "read_summary", "check", "format_summary", "verdict",
    "clopper_pearson_upper", "points_in_polygon", "boundary_enu", "pad_origin",
    "ellipse_outline", "ellipse_block", "cloud_ellipses", "sample_points",
    "member_decomposition",
]
