"""Walking shader node trees: what feeds a socket, and constant socket values."""

from typing import Any


def upstream(socket: Any) -> tuple[Any, Any]:
    """The node and output socket feeding ``socket``, through reroutes and muted nodes;
    ``(None, None)`` if nothing (or only a muted link) feeds it."""
    seen = 0
    while socket.is_linked and seen < 256:
        seen += 1
        link = socket.links[0]
        if getattr(link, "is_muted", False) or not getattr(link, "is_valid", True):
            return None, None
        node = link.from_node
        if node.bl_idname == "NodeReroute":
            socket = node.inputs[0]
            continue
        if node.mute:
            through = [li for li in node.internal_links if li.to_socket == link.from_socket]
            if not through:
                return None, None
            socket = through[0].from_socket
            continue
        return node, link.from_socket
    return None, None


def value(socket: Any) -> Any:
    """A socket's own (unlinked) value: a float, or a tuple for colours and vectors."""
    v = getattr(socket, "default_value", None)
    try:
        return tuple(v)
    except TypeError:
        return v


def input_named(node: Any, *names: str) -> Any:
    """The first enabled input with one of ``names`` (sockets were renamed across versions)."""
    for n in names:
        s = node.inputs.get(n)
        if s is not None and getattr(s, "enabled", True):
            return s
    return None


def constant_float(node: Any, name: str, default: float, where: str, report: Any) -> float:
    """The constant value of a float input; a linked one is reported and its own value used."""
    s = input_named(node, name)
    if s is None:
        return default
    if upstream(s)[0] is not None:
        report.warn(where, f"a linked '{name}' is not supported (its unlinked value is used)")
    return float(s.default_value)
