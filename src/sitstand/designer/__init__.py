"""The live designer (``sitstand designer``, docs/designer.md): a local web app where every
change of the person or the device re-solves the rise warm and redraws it.

``state`` (requests as validated scenario tables), ``worker`` (solver processes, latest
wins), ``results`` (the answer and its verdict), ``app`` (the Starlette app), ``static/``
(the page).
"""
