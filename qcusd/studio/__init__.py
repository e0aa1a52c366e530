"""``qcusd studio``: the authoring tools on the photograph, in the browser.

``server`` (the Starlette app and the command's serving loop), ``security`` (token, confined
paths), ``actions`` (one function per tool, each through the CLI's library functions, with
undo), ``state`` (the shot as the page shows it), ``images`` (plate, overlays, PNG bytes),
``preview`` (the progressive render in a worker process), ``static/`` (plain HTML/JS).
"""
