"""Planning: certificate, culling, screening, rows, the central and split steps, the SCP loop.

Layers inside, each importing only from those before it: culling -> certificate ->
screening -> variables -> rows -> central, split -> diagnosis -> scp; assignment.
"""
