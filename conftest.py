"""Shared pytest set-up for package tests (ros_ws/src/*/test) and system tests (tests/).

Each test session gets its own ROS_DOMAIN_ID so that concurrent runs on one machine
(two developers, CI and a benchmark) never hear each other's topics.
"""
import os
import random

import pytest


def pytest_configure(config):
    if "NERMO_TEST_DOMAIN_ID" not in os.environ:
        os.environ["NERMO_TEST_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 100))
    os.environ["ROS_DOMAIN_ID"] = os.environ["NERMO_TEST_DOMAIN_ID"]
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture
def ros_context():
    """An initialised rclpy context of its own, shut down after the test."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    context.try_shutdown()
