"""User-facing errors: the CLI prints the message as one line and exits with code 2."""

import re

# A setting named in a message, written `name`: a library call reads "name", the CLI "--name".
_SETTING = re.compile(r"`([a-z][a-z0-9_]*)`")


class DiffusebotError(Exception):
    """A problem with the user's input (a file, a setting, a recipe field).

    The message must fit on one line and name the offending file or setting. A setting is
    written between backticks, as in "`size_mm` must be positive": ``str(error)`` names it as the
    library's setting ("size_mm must be positive"), :meth:`for_cli` as the CLI's flag
    ("--size-mm must be positive"), so stage modules never spell a flag.
    """

    def __str__(self) -> str:
        return _SETTING.sub(r"\1", super().__str__())

    def for_cli(self) -> str:
        """The message with each setting named as its command-line flag."""
        return _SETTING.sub(lambda m: "--" + m.group(1).replace("_", "-"), super().__str__())


class ArtifactError(DiffusebotError):
    """An artifact file is missing, malformed, of the wrong kind, or holds bad values."""


class RecipeError(DiffusebotError):
    """A recipe file or override names an unknown key or gives a value of the wrong type."""
