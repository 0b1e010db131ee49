"""The ``curlbot`` sub-commands, one module each (``shot``, ``aim``, ``plan``, ``validate``,
``robot``, ``best``, ``demo``, ``studio``); :mod:`planning.cli` lists them and describes what a
sub-command module defines (``NAME``, ``HELP``, ``add_arguments``, ``run`` returning a typed
result).
"""
