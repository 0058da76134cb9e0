"""User-facing errors: the CLI prints the message as one line and exits with code 2."""


class DiffusebotError(Exception):
    """A problem with the user's input (a file, a flag, a recipe field).

    The message must fit on one line and name the offending file or field.
    """


class ArtifactError(DiffusebotError):
    """An artifact file is missing, malformed, of the wrong kind, or holds bad values."""


class RecipeError(DiffusebotError):
    """A recipe file or override names an unknown key or gives a value of the wrong type."""
