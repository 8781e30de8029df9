"""Scenes: scenario files read and checked (:mod:`.scenario`), run through fmpy
(:mod:`.runner`), swept into studies (:mod:`.study`), drawn (:mod:`.plots`) and summed up
(:mod:`.report`)."""
