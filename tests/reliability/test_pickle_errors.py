"""Every exception the package raises survives a pickle round trip (issue 14 item 3):
one bad case inside a process pool must not kill the batch."""

import pickle

from pathfollow.errors import ValidationError


def test_validation_error_pickle_round_trip():
    error = ValidationError("scenario.speed_kmh", 300.0, "must be in [0, 250] km/h")
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is ValidationError
    assert (copy.field, copy.value, copy.allowed) == ("scenario.speed_kmh", 300.0, "must be in [0, 250] km/h")
    assert str(copy) == str(error) == "invalid scenario.speed_kmh=300.0: must be in [0, 250] km/h"


def test_every_package_exception_class_pickles():
    import pathfollow.errors as errors_module

    classes = [value for value in vars(errors_module).values()
               if isinstance(value, type) and issubclass(value, BaseException)
               and value.__module__ == errors_module.__name__]
    assert classes, "no exception classes found"
    for cls in classes:
        error = cls("field", 1, "allowed")
        copy = pickle.loads(pickle.dumps(error))
        assert str(copy) == str(error)
