"""Robustness studies: trees x grid values x seeds, each case a ``drawbot-exec`` process.

``cases`` builds the cases and their identities, ``process`` runs one ``drawbot-exec``
with a time limit and a stop signal, ``rows`` turns a run into its row and keeps the rows
(one file per finished case, ``sweep.json`` and ``sweep.csv``), ``engines`` runs the cases
in local processes or as Ray tasks, ``progress`` shows them on the terminal.
"""
