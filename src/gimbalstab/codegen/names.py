"""Validation of the C identifier that prefixes every generated symbol and file."""

from __future__ import annotations

import re

from gimbalstab.errors import ConfigError

# C99 keywords, those added by C11 and C23, and the C23 spellings that replace macros.
C_KEYWORDS = frozenset(
    """
    auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while _Bool _Complex _Imaginary
    _Alignas _Alignof _Atomic _Generic _Noreturn _Static_assert _Thread_local
    alignas alignof bool constexpr false nullptr static_assert thread_local true typeof
    typeof_unqual _BitInt _Decimal32 _Decimal64 _Decimal128
    """.split()
)

# The headers of the C standard library (C99, C11, C23): a <name>.h next to the generated
# source would shadow one of them for any file that includes it with quotes.
C_STANDARD_HEADERS = frozenset((
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal stdarg "
    "stdbool stddef stdint stdio stdlib string tgmath time wchar wctype "
    "stdalign stdatomic stdnoreturn threads uchar stdbit stdckdint"
).split())

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")

EXAMPLE_STEM = "main_example"  # main_example.c is written next to <name>.c

# C99 (5.2.4.1) guarantees 31 significant initial characters in an external identifier;
# the longest generated one is <name>_reset.
MAX_NAME_LENGTH = 31 - len("_reset")


def check_c_name(name: str) -> str:
    """Return ``name`` if it can prefix the generated C symbols, else raise.

    Parameters
    ----------
    name
        The prefix of the files (``<name>.h``, ``<name>.c``), of the functions
        (``<name>_step``), of the types and, upper-cased, of the macros.

    Raises
    ------
    ConfigError
        If ``name`` is not an identifier of C (letters, digits and ``_``, not starting
        with a digit), starts with ``_`` (reserved to the implementation), is longer
        than :data:`MAX_NAME_LENGTH`, is a C keyword, names a header of the C standard library (``math``, ``stdio``, ...),
        or would overwrite ``main_example.c``.

    Examples
    --------
    >>> check_c_name("gimbal_lqg")
    'gimbal_lqg'
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"must be a non-empty C identifier, found {name!r}", key="name")
    if name.startswith("_"):
        raise ConfigError(f"{name!r} starts with '_', which C reserves to the implementation", key="name")
    if not _IDENTIFIER.match(name):
        raise ConfigError(
            f"{name!r} is not a valid C identifier (expected a letter, then letters, digits or '_')", key="name"
        )
    if len(name) > MAX_NAME_LENGTH:
        raise ConfigError(
            f"{name[:16]!r}... is {len(name)} characters long; at most {MAX_NAME_LENGTH} (C99 guarantees 31 "
            "significant characters in an external name such as <name>_reset)",
            key="name",
        )
    if name in C_KEYWORDS:
        raise ConfigError(f"{name!r} is a C keyword", key="name")
    if name.lower() in C_STANDARD_HEADERS:  # lower: a case-insensitive file system
        raise ConfigError(f"{name!r} would write {name}.h, which shadows the C standard header <{name.lower()}.h>", key="name")
    if name == EXAMPLE_STEM:
        raise ConfigError(f"{name!r} would overwrite {EXAMPLE_STEM}.c", key="name")
    return name
