"""Warnings collected during export and shown to the user once, as a summary."""

from dataclasses import dataclass, field


class ExportError(Exception):
    """The scene cannot be rendered (the message names the object, material or file)."""


@dataclass
class Report:
    """Approximations and unsupported features, grouped by message.

    ``warn("Material 'Glass'", "Sheen is not supported (ignored)")`` twice for two materials
    becomes one line naming both.
    """

    items: dict[str, list[str]] = field(default_factory=dict)

    def warn(self, source: str, message: str) -> None:
        sources = self.items.setdefault(message, [])
        if source not in sources:
            sources.append(source)

    def unsupported_node(self, material: str, node_name: str, node_type: str, fallback: str) -> None:
        """An unsupported node: what it was and what was rendered instead."""
        self.warn(f"{material}: node '{node_name}'", f"{node_type} is not supported ({fallback})")

    def summary(self, max_sources: int = 4) -> list[str]:
        lines = []
        for message, sources in self.items.items():
            shown = ", ".join(sources[:max_sources])
            more = len(sources) - max_sources
            if more > 0:
                shown += f" and {more} more"
            lines.append(f"{shown}: {message}")
        return lines

    def __bool__(self) -> bool:
        return bool(self.items)
