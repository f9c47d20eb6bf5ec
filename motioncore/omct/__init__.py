"""Objective Motion Cueing Test (OMCT): frequency responses of the tuned drive (docs/omct.md).

Ten tests (domain reference section 5: six direct, four cross-coupling) at twelve frequencies
``0.1 * 10**(0.2 k)`` rad/s, k = 0..11 (0.100 ... 15.849).  Each point is a time-domain run of the
*real* drive (the compiled kernel, not a linearisation) on a faded-in sinusoid; the first harmonic
of the output over an integer number of whole analysis periods, by least squares on (1, sin, cos),
gives gain and phase; the phase is unwrapped across frequencies.

All runs (one per distinct input: tests 7-8 reuse the runs of tests 1-2 and tests 9-10 those of
tests 4-5 when their amplitudes agree) go through one call of the compiled
:func:`motioncore.drive._many.run_many`.  The simulator's settling tail is turned off
(``settling_tail_s = 0``): it is irrelevant to a frequency response.

Units (``gain_unit``): tests 1-6 are dimensionless ratios (rad/rad, (m/s^2)/(m/s^2)); tests 7-8
are in g/rad (specific force in units of g per radian of aircraft attitude) and tests 9-10 in
rad/g (cab attitude per g of aircraft specific force), the normalised units of domain section 5.
Phase is in degrees, positive = output leads input.

>>> import motioncore as mc
>>> from motioncore.omct import omct
>>> r = omct(mc.ParameterSet.uniform(0.75, 0.3), mc.load_simulator("vms").pure_filter())  # doctest: +SKIP

The package's modules, by concept: ``_tests`` (the test definitions, frequencies, amplitudes, settings),
``_analytic`` (the washout's analytic responses, the input history, the first-harmonic fit), ``_criteria``
(criterion bands and their JSON files), ``_run`` (the runs and the results).
"""

from __future__ import annotations

from ._analytic import _Run as _Run  # the tests build runs
from ._analytic import input_history as input_history
from ._analytic import unwrap_deg, washout_response, washout_response_discrete
from ._criteria import Criteria, CriterionPoint, load_criteria, shipped_criteria
from ._run import OmctResult, OmctTestResult, omct
from ._run import settle_time as settle_time
from ._tests import _INPUT_COLUMN as _INPUT_COLUMN
from ._tests import (
    FREQUENCIES_RAD_S,
    MIN_SETTLE_TIME_CONSTANTS,
    TESTS,
    OmctSettings,
    OmctTest,
    amplitude_problem,
    amplitudes_from_json,
    default_amplitude,
)
from ._tests import KP_INDEX as KP_INDEX

__all__ = [
    "FREQUENCIES_RAD_S",
    "MIN_SETTLE_TIME_CONSTANTS",
    "TESTS",
    "OmctTest",
    "OmctSettings",
    "OmctTestResult",
    "OmctResult",
    "Criteria",
    "CriterionPoint",
    "omct",
    "default_amplitude",
    "amplitudes_from_json",
    "amplitude_problem",
    "washout_response",
    "washout_response_discrete",
    "unwrap_deg",
    "load_criteria",
    "shipped_criteria",
]

