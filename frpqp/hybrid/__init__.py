"""The hybrid system on top of the solver: formations, library, graph, controller, automaton, simulator.

Layers inside, each importing only from those before it: formations -> library ->
graph -> controller -> automaton -> tracking -> simulator -> batch.
"""
