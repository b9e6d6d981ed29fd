"""Built-in controllers, registered by name (filled in by the controller module)."""

from __future__ import annotations
