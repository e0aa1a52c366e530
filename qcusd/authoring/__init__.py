"""Authoring a shot from a photograph (the commands ``qcusd camera``, ``qcusd proxy plane`` and
``qcusd place``): pure functions on numpy arrays that turn calibration files, depth and clicks into
the numbers a shot needs. Writing them into USD is the commands' part (``qcusd/commands/``).
"""
