"""Errors a worker process raises come back to the parent pickled (``ProcessPoolExecutor``, Celery).

An exception whose ``__init__`` takes more than the message does not unpickle by default
(``cls(*args)`` with only the message): the pool then breaks and the caller gets
``BrokenProcessPool`` instead of the error. A 90 000 km wear forecast ended that way when one
load case stopped in a worker (``LoadCaseRunStopped`` missing ``measure``).
"""

import pickle
from concurrent.futures import ProcessPoolExecutor

import pytest

from backend.physics.profiles.errors import ProfileFormatError
from backend.physics.track.formats import LineFormatError
from backend.physics.track.irregularity import IrregularityFormatError
from backend.physics.track.line import LineValidationError
from backend.physics.wear.simulation import LoadCaseRunStopped

ERRORS = [
    (LoadCaseRunStopped("load case 'R100': the run derailed at 12 s", "derailed"), ("measure",)),
    (LineValidationError(3, "radius", "must be > 0 m"), ("section", "field", "reason")),
    (LineFormatError("not a number", row=4, column="radius_m", source="line.csv"), ("reason", "row", "column", "source")),
    (IrregularityFormatError("gap in chainage", row=9, column="s_m", source="irr.csv"), ("reason", "row", "column")),
    (ProfileFormatError("no points", filename="a.whl", line=3, code="empty"), ("reason", "filename", "line", "code")),
]


@pytest.mark.parametrize(("error", "fields"), ERRORS, ids=[type(e).__name__ for e, _ in ERRORS])
def test_error_survives_pickling_with_its_fields(error, fields):
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert str(back) == str(error)
    for f in fields:
        assert getattr(back, f) == getattr(error, f)


def test_a_combined_line_error_keeps_every_error():
    errors = [LineFormatError("bad radius", row=2, column="radius_m"), LineFormatError("bad cant", row=5, column="cant_mm")]
    back = pickle.loads(pickle.dumps(LineFormatError.of(errors)))
    assert [(e.row, e.column, e.reason) for e in back.errors] == [(2, "radius_m", "bad radius"), (5, "cant_mm", "bad cant")]
    single = pickle.loads(pickle.dumps(errors[0]))
    assert single.errors == [single]


def _stop(_: int) -> None:
    raise LoadCaseRunStopped("load case 'R600_right_300': the run stopped", "contact_geometry")


def test_a_stopped_load_case_reaches_the_parent_from_a_worker_process():
    with ProcessPoolExecutor(max_workers=1) as pool:
        with pytest.raises(LoadCaseRunStopped) as err:
            pool.submit(_stop, 0).result()
    assert err.value.measure == "contact_geometry"
