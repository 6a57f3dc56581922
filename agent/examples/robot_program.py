"""A robot program in Python that talks to `fleetkb agent serve` through
PyPI pykb, unchanged (pip install pykb). The conformance suite runs it
(testsuite/tests/pykb_service.rs), so the README's copy stays true.
Usage: robot_program.py [PORT] (default 6969, pykb's)."""

import sys

import kb

port = int(sys.argv[1]) if len(sys.argv) > 1 else 6969
with kb.KB(port=port) as k:
    # What the robot perceives goes in its own model; what Tom believes, in his.
    k += ["cup1 rdf:type Mug", "cup1 isOn table1", 'cup1 rdfs:label "my cup"']
    k.add(["cup1 isOn shelf1"], models=["tom"])
    print("the robot:", k.find(["?o isOn ?where"], ["?o", "?where"]))
    print("tom:", k.find(["?o isOn ?where"], ["?o", "?where"], ["tom"]))
    print("'my cup' is", k.lookup("my cup"))
    # Be told when inference makes a pattern true: nothing states Tableware.
    k.subscribe(["?x rdf:type Tableware"])
    k += ["cup2 rdf:type Mug"]
    print("event:", k.events.get(timeout=10)[1])
