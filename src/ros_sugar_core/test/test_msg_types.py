"""Interface types resolve through the ament index before any import; only generated classes of that package."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from std_srvs.srv import Trigger

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.errors import InvalidAction, SerializationError, UnknownMessageType, UnknownServiceType
from ros_sugar.io import Topic
from ros_sugar.io.msg_types import import_msg_type, import_srv_type, registered_interfaces
from ros_sugar.io.supported_types import Float32

FAKE = "sugar_fake_msgs"


@pytest.fixture
def fake_package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """An interface package `sugar_fake_msgs` registering msg/Thing, whose msg module re-exports std_msgs' Float32."""
    index = tmp_path / "prefix" / "share" / "ament_index" / "resource_index" / "rosidl_interfaces"
    index.mkdir(parents=True)
    (index / FAKE).write_text("msg/Thing.idl\nmsg/Thing.msg\nsrv/Ping.idl\nsrv/Ping.srv\n")
    pkg = tmp_path / "python" / FAKE
    (pkg / "msg").mkdir(parents=True)
    (pkg / "srv").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "msg" / "__init__.py").write_text("from std_msgs.msg import Float32 as Thing\nOther = Thing\n")
    (pkg / "srv" / "__init__.py").write_text("from std_srvs.srv import Trigger as Ping\n")
    monkeypatch.syspath_prepend(str(tmp_path / "python"))
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path / 'prefix'}{os.pathsep}{os.environ['AMENT_PREFIX_PATH']}")
    registered_interfaces.cache_clear()
    yield pkg
    registered_interfaces.cache_clear()
    for name in [m for m in sys.modules if m.split(".")[0] == FAKE]:
        del sys.modules[name]


def _forget(module: str) -> None:
    sys.modules.pop(module, None)


@pytest.mark.parametrize(("name", "fragment"), [
    ("this/msg/X", "no message package 'this' (not registered as a ROS interface package"),
    ("antigravity/msg/Fly", "no message package 'antigravity'"),
])
def test_unregistered_packages_are_never_imported(name: str, fragment: str, capsys: pytest.CaptureFixture[str]) -> None:
    """'this/msg/X' is refused without importing `this` (no Zen of Python on stdout)."""
    package = name.split("/")[0]
    _forget(package)
    with pytest.raises(UnknownMessageType, match=fragment.replace("(", r"\(")):
        Topic(name="/x", msg_type=name)
    assert package not in sys.modules
    assert "Beautiful is better" not in capsys.readouterr().out


def test_json_type_names_are_never_imported_either(capsys: pytest.CaptureFixture[str]) -> None:
    """Condition topics, $msg arguments and service types from JSON go through the index too."""
    _forget("this")
    event = json.loads(Event(Topic(name="/b", msg_type=Float32)).to_json())
    event["condition"]["topics"]["/b"]["msg_type"] = "this/msg/X"
    with pytest.raises(SerializationError, match="no message package 'this'"):
        Event.from_dict(event)
    action = Action.component_method("nav", "go").to_dict()
    action["args"] = [{"$msg": "this/msg/X", "fields": {}}]
    with pytest.raises(SerializationError, match=r"action.args\[0\].\$msg: .*no message package 'this'"):
        Action.from_dict(action)
    srv = actions.send_srv_request(srv_name="/reset", srv_type=Trigger).to_dict()
    srv["kwargs"]["srv_type"] = "this/srv/X"
    with pytest.raises(SerializationError, match="no service package 'this'"):
        Action.from_dict(srv)
    with pytest.raises(InvalidAction, match="no service package 'this'"):
        actions.send_srv_request(srv_name="/x", srv_type="this/srv/X")
    assert "this" not in sys.modules
    assert "Beautiful is better" not in capsys.readouterr().out


def test_registered_package_imports_only_types_it_registers(fake_package: Path) -> None:
    """A type the package does not register is refused before its module is imported."""
    with pytest.raises(UnknownMessageType, match=f"'{FAKE}' has no message 'Other'"):
        import_msg_type(f"{FAKE}/msg/Other")
    assert FAKE not in sys.modules


def test_class_must_be_generated_in_that_packages_module(fake_package: Path) -> None:
    """A registered name bound to another package's class (Float32 re-exported) is refused: module origin."""
    with pytest.raises(UnknownMessageType, match=f"'{FAKE}.msg.Thing' is not a generated message class of "
                                                 f"'{FAKE}.msg'"):
        import_msg_type(f"{FAKE}/msg/Thing")
    with pytest.raises(UnknownServiceType, match="is not a generated service class"):
        import_srv_type(f"{FAKE}/srv/Ping")


def test_msg_and_srv_share_one_resolver() -> None:
    """pkg/srv/Type resolves services and only services; a msg name is not a service and vice versa."""
    assert import_srv_type("std_srvs/srv/Trigger") is Trigger
    with pytest.raises(UnknownServiceType, match="not of the form 'pkg/srv/Type'"):
        import_srv_type("std_msgs/msg/Float32")
    with pytest.raises(UnknownServiceType, match="'std_srvs' has no service 'Nope'"):
        import_srv_type("std_srvs/srv/Nope")
    with pytest.raises(UnknownMessageType, match="not of the form 'pkg/msg/Type'"):
        import_msg_type("std_srvs/srv/Trigger")
    assert registered_interfaces("std_msgs") is not None and "msg/Float32" in (registered_interfaces("std_msgs") or ())
