"""The project's own error types: every user-caused problem is a :class:`WgpuCarsError`.

Each message is one line that names the file (or setting, or output), the key
or line, and the problem. The command line prints ``error: <message>`` and
exits with status 2; it never shows a traceback for these. Anything else that
escapes is a bug in wgpu-cars.

This module imports nothing from the package, so every module can use it
without an import cycle.
"""

from __future__ import annotations

import warnings


class WgpuCarsError(Exception):
    """Base class of every error a user can cause (bad input, bad setting, missing driver)."""


class AssetError(WgpuCarsError, ValueError):
    """A model, texture, environment or scene file that cannot be used. The message names it."""


class SettingsError(WgpuCarsError, ValueError):
    """A setting, preset or API argument with a bad key or value."""


class OutputError(WgpuCarsError, ValueError):
    """An output path that cannot or must not be written (unsupported format, would overwrite an input)."""


class NoAdapterError(WgpuCarsError, RuntimeError):
    """wgpu finds no usable adapter; the message names what was found and what to install."""


class ShaderError(WgpuCarsError, RuntimeError):
    """A shader failed to load or compile; the message names file and line."""


class AssetWarning(UserWarning):
    """Something in an asset was wrong but has a safe fallback (a missing texture, say)."""


def warn(message: str) -> None:
    """Warn about an asset problem that has a safe fallback (shown as one ``warning:`` line by the CLI)."""
    warnings.warn(message, AssetWarning, stacklevel=3)
