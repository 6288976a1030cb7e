"""Tests against real autopilot SITL executables (marker ``real_autopilot``)."""
