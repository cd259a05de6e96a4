"""Expected errors read as one message: what the entry points (`run.py`, `train.py`) print.

An error the project raises on purpose (a missing bank, checkpoint or dataset, an unknown
name, a config typo, a VLM that is not configured, ...) already names the problem and its
fix; a stack of frames above it only hides it. `hydra_entry` runs a `@hydra.main` function
so that such an error prints as ``Error: <message>`` and exits 1, while any other exception
(a bug) keeps its traceback; ``HYDRA_FULL_ERROR=1`` keeps the traceback for every error.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable


def expected_errors() -> tuple[type[BaseException], ...]:
    """The error types whose message is the whole story (imported when one is to be told apart)."""
    from hydra.errors import HydraException

    from roboreel.banks.bank import BankError
    from roboreel.demos.layout import DemoDataError
    from roboreel.policies.learned import VisualMismatchError
    from roboreel.protocol.executors import ExecutorError
    from roboreel.protocol.lock import RunFileLocked
    from roboreel.protocol.physx import GPUUnavailable
    from roboreel.protocol.records import ConfigMismatchError
    from roboreel.registry import UnknownNameError
    from roboreel.results.frame import RecordError
    from roboreel.sweeps import UnknownRowError
    from roboreel.training.checkpoint import CheckpointError
    from roboreel.training.episodes import LeakageError, TrainingDataError
    from roboreel.training.loop import NotTrainableError
    from roboreel.vlm.client import VLMNotConfiguredError

    return (HydraException, BankError, DemoDataError, VisualMismatchError, ExecutorError, GPUUnavailable,
            RunFileLocked, ConfigMismatchError, UnknownNameError, RecordError, UnknownRowError, CheckpointError,
            LeakageError, TrainingDataError, NotTrainableError, VLMNotConfiguredError)


def message(exc: BaseException) -> str:
    """The error's text with its notes (what was being built when it was raised)."""
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    return "\n".join([text, *getattr(exc, "__notes__", [])])


def hydra_entry(main: Callable[[], object]) -> None:
    """Run a `@hydra.main` function; an expected error prints its message alone and exits 1.

    Hydra is asked for the raw exception (``HYDRA_FULL_ERROR=1`` for this process) so that the
    error can be told apart here; a bug is raised on with its full traceback, as before.
    """
    before = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        main()
    except Exception as exc:
        if before == "1" or not isinstance(exc, expected_errors()):
            raise
        print(f"Error: {message(exc)}\n(HYDRA_FULL_ERROR=1 shows the traceback)", file=sys.stderr)
        sys.exit(1)
    finally:
        if before is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = before
