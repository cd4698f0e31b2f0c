"""Walking shader node trees: what feeds a socket, and constant socket values."""

from typing import Any


def upstream(socket: Any) -> tuple[Any, Any]:
    """The node and output socket feeding ``socket``, through reroutes, muted nodes and node
    groups (flattened: a group's output leads into its tree, its Group Input back out to the
    group node's inputs); ``(None, None)`` if nothing (or only a muted link) feeds it. A node
    inside a group comes back as a :class:`GroupedNode`, which behaves as the node does."""
    kind, node, out = _walk(socket)
    return (node, out) if kind == "node" else (None, None)


def _walk(socket: Any) -> tuple[str, Any, Any]:
    """Follows ``socket``'s link: ``("node", node, output)`` for the node feeding it, or
    ``("value", socket, None)`` with the unlinked socket whose own value applies."""
    path: tuple[Any, ...] = ()
    if isinstance(socket, GroupedSocket):
        socket, path = socket.real, socket.path
    seen = 0
    while socket.is_linked and seen < 256:
        seen += 1
        link = socket.links[0]
        if getattr(link, "is_muted", False) or not getattr(link, "is_valid", True):
            return "none", None, None
        node = link.from_node
        if node.bl_idname == "NodeReroute":
            socket = node.inputs[0]
            continue
        if node.mute:
            through = [li for li in node.internal_links if li.to_socket == link.from_socket]
            if not through:
                return "none", None, None
            socket = through[0].from_socket
            continue
        if node.bl_idname == "NodeGroupInput" and path:
            outer = _by_identifier(path[-1].inputs, link.from_socket.identifier)
            if outer is None:
                return "none", None, None
            socket, path = outer, path[:-1]
            continue
        if node.bl_idname == "ShaderNodeGroup" and len(path) < 32:
            inner = _group_output_socket(node, link.from_socket.identifier)
            if inner is not None:
                socket, path = inner, (*path, node)
                continue
        return "node", _wrap(node, path), _wrap_socket(link.from_socket, path)
    return "value", _wrap_socket(socket, path), None


def _by_identifier(sockets: Any, identifier: str) -> Any:
    return next((s for s in sockets if s.identifier == identifier), None)


def _group_output_socket(group: Any, identifier: str) -> Any:
    """The input of ``group``'s active Group Output that its output ``identifier`` shows, or
    None for a group without a tree or an output (reported as an unsupported node)."""
    tree = getattr(group, "node_tree", None)
    if tree is None:
        return None
    outputs = [n for n in tree.nodes if n.bl_idname == "NodeGroupOutput"]
    active = [n for n in outputs if getattr(n, "is_active_output", False)] or outputs
    return _by_identifier(active[0].inputs, identifier) if active else None


def _wrap(node: Any, path: tuple[Any, ...]) -> Any:
    return GroupedNode(node, path) if path else node


def _wrap_socket(socket: Any, path: tuple[Any, ...]) -> Any:
    return GroupedSocket(socket, path) if path else socket


class _InGroup:
    """A Blender node or socket (``real``) inside the group nodes ``path`` (outermost first),
    answering for it except where the subclass knows better."""

    def __init__(self, real: Any, path: tuple[Any, ...]) -> None:
        self.real, self.path = real, path

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)


class GroupedNode(_InGroup):
    """A node inside (nested) node groups, seen from the material: its inputs follow Group
    Input links out to the group nodes' inputs, its name is prefixed with the groups', and
    ``as_pointer`` tells one group instance's copy from another's."""

    @property
    def name(self) -> str:
        return "/".join([g.name for g in self.path] + [self.real.name])

    @property
    def inputs(self) -> "_Sockets":
        return _Sockets(self.real.inputs, self.path)

    @property
    def outputs(self) -> "_Sockets":
        return _Sockets(self.real.outputs, self.path)

    def as_pointer(self) -> int:
        return hash((self.real.as_pointer(), *(g.as_pointer() for g in self.path)))


class GroupedSocket(_InGroup):
    """A socket of a :class:`GroupedNode`: an input linked (through reroutes) to a Group Input
    takes the group node's input, its value included."""

    @property
    def node(self) -> Any:
        return GroupedNode(self.real.node, self.path)

    @property
    def is_linked(self) -> bool:
        return _walk(self)[0] == "node"

    @property
    def default_value(self) -> Any:
        kind, s, _ = _walk(self)
        s = s if kind == "value" else self
        s = s.real if isinstance(s, GroupedSocket) else s
        return s.default_value


class _Sockets:
    """A node's inputs or outputs as :class:`GroupedSocket`s (by index, name or iteration)."""

    def __init__(self, sockets: Any, path: tuple[Any, ...]) -> None:
        self._s, self._path = sockets, path

    def __getitem__(self, key: Any) -> GroupedSocket:
        return GroupedSocket(self._s[key], self._path)

    def get(self, key: str, default: Any = None) -> Any:
        s = self._s.get(key)
        return default if s is None else GroupedSocket(s, self._path)

    def __iter__(self) -> Any:
        return (GroupedSocket(s, self._path) for s in self._s)

    def __len__(self) -> int:
        return len(self._s)


def value(socket: Any) -> Any:
    """A socket's own (unlinked) value: a float, or a tuple for colours and vectors. Through a
    node group whose output is not linked inside, the value of that Group Output input."""
    kind, s, _ = _walk(socket) if hasattr(socket, "is_linked") else ("none", None, None)
    v = getattr(s if kind == "value" else socket, "default_value", None)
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
