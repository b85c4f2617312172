"""A stand-in for ``UILayout`` that checks what a panel's ``draw()`` asks for.

bpy as a module never draws panels, so a typo in a property or operator name would only show
in a real Blender.  This layout accepts the calls our panels make and verifies each against
Blender's own registry: properties exist on their data, operators are registered, operator
properties exist.
"""

from __future__ import annotations

import bpy


class DrawError(AssertionError):
    pass


class _OperatorProps:
    def __init__(self, idname: str):
        module, name = idname.split(".")
        self._rna = getattr(getattr(bpy.ops, module), name).get_rna_type()

    def __setattr__(self, key, value):
        if key != "_rna" and key not in self._rna.properties:
            raise DrawError(f"operator has no property {key!r}")
        object.__setattr__(self, key, value)


class FakeLayout:
    def __init__(self, calls: list):
        self.calls = calls

    def _child(self, *args, **kwargs):
        return FakeLayout(self.calls)

    box = row = column = split = _child

    def label(self, text="", icon="NONE", **kwargs):
        self.calls.append(("label", text))

    def prop(self, data, name, **kwargs):
        if name not in data.bl_rna.properties:
            raise DrawError(f"{data.bl_rna.identifier} has no property {name!r}")
        self.calls.append(("prop", name))

    def prop_search(self, data, name, search_data, search_name, **kwargs):
        self.prop(data, name)
        if search_name not in search_data.bl_rna.properties:
            raise DrawError(f"{search_data.bl_rna.identifier} has no property {search_name!r}")
        self.calls.append(("search", name))

    def operator(self, idname, **kwargs):
        module, name = idname.split(".")
        if not hasattr(getattr(bpy.ops, module), name):
            raise DrawError(f"no operator {idname}")
        self.calls.append(("operator", idname))
        return _OperatorProps(idname)

    def template_list(self, listtype, listid, data, propname, active_data, active_propname, **kwargs):
        if not hasattr(bpy.types, listtype):
            raise DrawError(f"no UIList {listtype}")
        for owner, name in ((data, propname), (active_data, active_propname)):
            if name not in owner.bl_rna.properties:
                raise DrawError(f"{owner.bl_rna.identifier} has no property {name!r}")
        ui_list = getattr(bpy.types, listtype)
        for index, item in enumerate(getattr(data, propname)):
            ui_list.draw_item(None, bpy.context, FakeLayout(self.calls), data, item, 0, active_data,
                              active_propname, index)
        self.calls.append(("list", listtype))


def _fake_self(panel_cls, calls: list):
    """An instance-like stand-in for ``panel_cls``: the methods and attributes of its module's classes
    (its mixins too; not bpy's), with a :class:`FakeLayout` as ``layout``."""
    namespace: dict = {}
    for klass in reversed(panel_cls.__mro__):
        if klass.__module__ == panel_cls.__module__:
            namespace.update({k: v for k, v in vars(klass).items() if not k.startswith("__")})
    namespace["layout"] = FakeLayout(calls)
    return type("_Self", (), namespace)()


def sub_panels(panel_cls) -> list:
    """The registered panels whose ``bl_parent_id`` is ``panel_cls``, in registration order."""
    return [cls for cls in bpy.types.Panel.__subclasses__()
            if getattr(cls, "bl_parent_id", "") == panel_cls.bl_idname and getattr(cls, "is_registered", False)]


def draw_panel(panel_cls) -> list:
    """Run ``panel_cls.draw`` against the current context, then every sub-panel whose ``poll``
    passes (headers too), as Blender would; return the calls they made."""
    calls: list = []
    this = _fake_self(panel_cls, calls)
    if hasattr(panel_cls, "draw_header"):
        this.draw_header(bpy.context)
    panel_cls.draw(this, bpy.context)
    for child in sub_panels(panel_cls):
        if not hasattr(child, "poll") or child.poll(bpy.context):
            calls.append(("panel", child.bl_idname))
            calls += draw_panel(child)
    return calls
