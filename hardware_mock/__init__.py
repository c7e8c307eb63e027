"""hardware_mock package."""
