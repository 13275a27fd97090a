"""`ros_sugar.core.recipe_id`: the recipe a request or a process instance belongs to (pure, no ROS)."""

from __future__ import annotations

import pytest

from ros_sugar.core.recipe_id import (
    RECIPE_ENV,
    env_recipe_id,
    instance_id,
    new_recipe_id,
    of_recipe,
    recipe_of,
    register,
    split_tag,
    tagged,
)


def test_a_tagged_request_splits_back_and_an_untagged_one_is_anyones() -> None:
    recipe = new_recipe_id()
    assert len(recipe) == 8 and int(recipe, 16) >= 0
    assert split_tag(tagged("battery low @ 5 %", recipe)) == ("battery low @ 5 %", recipe)
    assert split_tag(tagged("worker", "")) == ("worker", "")
    assert split_tag("worker @robot1") == ("worker @robot1", "")  # not a recipe id: part of the text
    assert split_tag("worker @0123abcd\n") == ("worker @0123abcd\n", "")


def test_an_instance_is_of_the_recipe_whose_launcher_made_its_id() -> None:
    ident = instance_id("worker", 2, "0123abcd")
    assert ident.startswith("worker-2-") and of_recipe(ident, "0123abcd")
    assert not of_recipe(ident, "89abcdef") and not of_recipe("4242-1797465508", "0123abcd")
    assert of_recipe("anything", "")  # no recipe known: every instance


class _Node:
    def __init__(self, context: object, own: str = "") -> None:
        self.context = context
        if own:
            self.sugar_recipe_id = own


class _Context:
    pass


def test_a_nodes_recipe_is_its_own_else_its_contexts_else_the_environments(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(RECIPE_ENV, raising=False)
    context = _Context()
    assert recipe_of(_Node(context)) == "" and env_recipe_id() == ""
    monkeypatch.setenv(RECIPE_ENV, "not an id")
    assert env_recipe_id() == ""
    monkeypatch.setenv(RECIPE_ENV, "0123abcd")
    assert recipe_of(_Node(context)) == "0123abcd"
    register(context, "89abcdef")
    assert recipe_of(_Node(context)) == "89abcdef"
    assert recipe_of(_Node(context, own="fedcba98")) == "fedcba98"
