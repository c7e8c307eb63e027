"""Plot views and header indicators of the main window."""
