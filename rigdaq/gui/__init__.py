"""The ``rigdaq`` Qt GUI: views over the acquisition engine and the live model.

Nothing in here computes: :mod:`rigdaq.live` computes (off the GUI thread) and
the views copy its :class:`~rigdaq.live.LiveState` into reused curves from a
``QTimer``.
"""
