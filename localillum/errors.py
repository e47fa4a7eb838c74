"""The error kinds every command tells apart, one exit code each (``localillum_cli.main``).

- :class:`InputError` (exit 2): what the user gave is wrong: a scene file, a key, a command-line
  option, an output path. The message is one line naming the file, key or option and what was
  expected. :class:`~localillum.scene.SceneError` and :class:`OutputError` are input errors.
- :class:`RunFailure` (exit 1): valid input, but the run could not finish: out of memory, a full
  disk, a reference over its time budget. The message says what ran out and what to change.
- An interrupt (SIGINT, SIGTERM) is exit 130, with every temporary file removed.

Both are ``ValueError`` / ``RuntimeError`` subclasses, so older ``except ValueError`` code still
catches the input errors it caught before.
"""

from __future__ import annotations

__all__ = [
    "EXIT_FAILURE",
    "EXIT_INPUT",
    "EXIT_INTERRUPTED",
    "InputError",
    "OutputError",
    "RadianceOverflowWarning",
    "RunFailure",
]

#: Exit status of a bad input (the same as argparse's usage errors).
EXIT_INPUT = 2
#: Exit status of a run that failed on valid input.
EXIT_FAILURE = 1
#: Exit status of an interrupted run (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130


class InputError(ValueError):
    """Bad input (exit 2): the message names the file, key or option and what was expected."""


class OutputError(InputError):
    """An output path that must not be written (an input of the same run, a special file, a
    directory, a wrong extension)."""


class RunFailure(RuntimeError):
    """A run that failed on valid input (exit 1): out of memory, disk full, time budget."""


class RadianceOverflowWarning(RuntimeWarning):
    """Pixels whose radiance is beyond float32 (set to 0 by the framebuffer). The command line
    turns it into a bad-input error (exit 2): the lights are too strong for the scene's distances."""
