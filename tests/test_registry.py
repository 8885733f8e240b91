"""The one registry of every plug-in kind (posereg.registry), and what the models' entries carry."""

import pytest

from posereg.errors import PoseregError
from posereg.registry import Registry


def test_register_keeps_order_object_and_metadata():
    reg = Registry("widget")

    @reg.register(colour="red")
    def first():
        return 1

    reg.add("second", None, colour="blue", size=2)
    assert first() == 1 and reg.get("first") is first  # the decorator returns the object unchanged
    assert reg.names() == ["first", "second"] and list(reg) == ["first", "second"] and len(reg) == 2
    entry = reg.entry("second")
    assert (entry.name, entry.obj, entry.colour, entry.size) == ("second", None, "blue", 2)
    assert dict(reg.entry("first").meta) == {"colour": "red"}
    assert "first" in reg and "third" not in reg
    with pytest.raises(AttributeError, match="'first' has no 'size'"):
        reg.entry("first").size
    with pytest.raises(TypeError):
        entry.meta["size"] = 3  # read-only


def test_unknown_name_is_one_line_naming_the_param_and_the_choices():
    reg = Registry("widget")
    reg.add("a")
    reg.add("b")
    with pytest.raises(PoseregError, match=r"^widgets\.kind: unknown widget 'c'; expected one of a, b$"):
        reg.get("c", "widgets.kind")
    with pytest.raises(PoseregError, match=r"^unknown widget 'c'; expected one of a, b$"):
        reg.entry("c")


def test_a_name_registers_once():
    reg = Registry("widget")
    reg.add("a")
    with pytest.raises(ValueError, match="widget 'a' registered twice"):
        reg.add("a")


def test_load_runs_once_before_the_first_lookup():
    calls = []
    reg = Registry("widget", load=lambda: calls.append(reg.add("late")))
    assert calls == []
    assert reg.names() == ["late"] and "late" in reg and len(calls) == 1
    reg.entry("late")
    assert len(calls) == 1


def test_every_architecture_states_its_family_depth_and_order():
    import torch

    from posereg.models import CAPSULE_FAMILY, MODELS, POSENET_FAMILY, SPACEYNET_FAMILY, create_model

    entries = sorted(MODELS.entries(), key=lambda e: e.order)
    assert [e.name for e in entries] == ["posenet", "contextualnet", "spaceynet_v1", "spaceynet_v2", "posecap",
                                         "posecap_split", "emposecap"]
    assert [e.family for e in entries] == [POSENET_FAMILY] + [SPACEYNET_FAMILY] * 3 + [CAPSULE_FAMILY] * 3
    small = {"posenet": {}, "contextualnet": {}, "spaceynet_v1": {"base_width": 2}, "spaceynet_v2": {"base_width": 2},
             "posecap": {"input_size": 32}, "posecap_split": {"input_size": 32}, "emposecap": {}}
    torch.manual_seed(0)
    for e in entries:
        assert e.predicts_depth == (e.name in ("spaceynet_v1", "spaceynet_v2")), e.name
        assert create_model(e.name, **small[e.name]).predicts_depth == e.predicts_depth, e.name
