"""ROS names: Sugar's rules (ros_sugar.io.names, no rclpy) agree with rclpy's own validators."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from rclpy.validate_full_topic_name import validate_full_topic_name
from rclpy.validate_node_name import validate_node_name
from rclpy.validate_topic_name import validate_topic_name

from ros_sugar.io.names import MAX_NODE_NAME_LENGTH, MAX_TOPIC_NAME_LENGTH, node_name_error, topic_name_error

# Refusals that rclpy's validators leave to the name's expansion in a node (rcl_expand_topic_name,
# then rmw_validate_full_topic_name): Sugar refuses them at once, whatever the node.
_EXPANSION_RULES = ("unknown substitution", "repeated '/'", "'~' is followed by '/'")


def _takes(validate: Callable[[str], Any], name: str) -> bool:
    try:
        validate(name)
    except Exception:  # rclpy's Invalid*NameException
        return False
    return True


def _names(alphabet: str, longest: int) -> Iterator[str]:
    for length in range(longest + 1):
        yield from ("".join(chars) for chars in itertools.product(alphabet, repeat=length))


def test_topic_names_agree_with_rclpy() -> None:
    """Every name of up to 5 characters over `a1_/~{}.`: Sugar takes it exactly when rclpy does."""
    disagree = []
    for name in _names("a1_/~{}.", 5):
        ros = _takes(validate_topic_name, name)
        if "~" not in name and "{" not in name:  # a plain name: its expansion is known, check it too
            ros = ros and _takes(validate_full_topic_name, name if name.startswith("/") else f"/{name}")
        problem = topic_name_error(name)
        if (problem is None and not ros) or (problem is not None and ros and not problem.startswith(_EXPANSION_RULES)):
            disagree.append((name, problem))
    assert disagree == []


@pytest.mark.parametrize("name", ["/battery\n", "/a\0b", "/caf\u00e9", "/a b", "/" + "a" * MAX_TOPIC_NAME_LENGTH])
def test_topic_names_rclpy_cuts_or_refuses_are_refused(name: str) -> None:
    """A newline, a NUL, non-ASCII, one character too long: refused, with why."""
    assert topic_name_error(name) is not None


def test_a_nul_is_refused_although_rclpy_validates_the_name_cut_at_it() -> None:
    """rclpy checks "/a\\0b" as the C string "/a" and takes it; the node would then use "/a"."""
    assert _takes(validate_full_topic_name, "/a\0b")
    assert "NUL" in str(topic_name_error("/a\0b")) or "'\\x00'" in str(topic_name_error("/a\0b"))


def test_node_names_agree_with_rclpy() -> None:
    """Every name of up to 5 characters over `a1_/ ~.`, and the length limit: as rclpy.validate_node_name."""
    names = [*_names("a1_/ ~.", 5), "a" * MAX_NODE_NAME_LENGTH, "a" * (MAX_NODE_NAME_LENGTH + 1), "nav\n", "n\u00e4v"]
    assert [n for n in names if (node_name_error(n) is None) != _takes(validate_node_name, n)] == []


@pytest.mark.parametrize("name", [None, 3, b"/x"])
def test_names_that_are_not_str_are_refused(name: Any) -> None:
    """A name is a str: anything else is refused with why (never a raw TypeError)."""
    assert "str" in str(topic_name_error(name)) and "str" in str(node_name_error(name))
