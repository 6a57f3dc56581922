"""Drives a running `fleetkb agent serve` with PyPI pykb, unchanged, the way
robot programs of the ORO / KnowledgeCore family do (seed 001's knowledge
base examples). Usage: pykb_service.py PORT. Prints one line per check and
exits non-zero at the first that fails."""

import queue
import sys

import kb

PORT = int(sys.argv[1])


def check(name, got, want):
    if got != want:
        print(f"FAIL {name}: got {got!r}, want {want!r}")
        sys.exit(1)
    print(f"ok {name}")


def refused(name, call, exception):
    try:
        call()
    except kb.KbError as e:
        text = str(e)
        if exception not in text:
            print(f"FAIL {name}: refused with {text!r}, want {exception}")
            sys.exit(1)
        print(f"ok {name}")
        return
    print(f"FAIL {name}: not refused")
    sys.exit(1)


with kb.KB(port=PORT) as k:
    k.clear()  # what the README's robot program left
    check("hello names fleetkb", "fleetkb" in k.hello(), True)
    names = {m.split("(")[0] for m in k.methods()}
    for m in ["methods", "hello", "add", "revise", "safe_add", "retract", "remove",
              "update", "find", "exist", "about", "lookup", "label", "details",
              "clear", "subscribe", "close"]:
        check(f"methods lists {m}", m in names, True)

    # Models: the robot's own (myself, the default) and a human's.
    k += ["johnny rdf:type Human", 'johnny rdfs:label "Johnny"@en']
    k.add(["johnny sees cup1", "cup1 isOn table1"], models=["johnny"])
    check("the human's model holds what he sees",
          k.find(["johnny sees ?o"], models=["johnny"]), [{"o": "cup1"}])
    check("the robot's model does not", k.find(["johnny sees ?o"]), [])
    check("exist in the robot's model", k.exist(["johnny rdf:type Human"]), True)
    check("'in' goes through exist", "johnny rdf:type Human" in k, True)

    # Lookup by label, in any language the ontology labels.
    check("lookup by label", k.lookup("Johnny"), [["johnny", "instance"]])
    check("lookup a class by its French label", k.lookup("banane"), [["Banana", "class"]])
    check("label of a class", k.label("Banana")["fr"], "banane")

    # A find with variables, and pykb's wildcard form.
    k += ["johnny looksAt cup1", "cup1 rdf:type Mug"]
    check("find with variables",
          k.find(["?agent rdf:type Human", "?agent looksAt ?obj"], ["?agent", "?obj"]),
          [{"agent": "johnny", "obj": "cup1"}])
    check("kb[...] with a wildcard", k["* rdf:type Human"], [{"var1": "johnny"}])
    check("find through inference (Mug is Tableware)",
          k.find(["?x rdf:type Tableware"]), [{"x": "cup1"}])

    # An event firing through inference: nothing states Tableware.
    events = queue.Queue()
    k.subscribe(["?x rdf:type Tableware"], events.put)
    k += ["cup2 rdf:type Mug"]
    check("an event fires through inference", events.get(timeout=30), [{"x": "cup2"}])
    polled = k.subscribe(["?h isVisible true", "?h rdf:type Human"], one_shot=True)
    k += ["johnny isVisible true"]
    check("a polled one-shot event", k.events.get(timeout=30), (polled, [{"h": "johnny"}]))

    # update replaces a functional property's value; safe_add refuses a second.
    k += ["cup1 hasColor red"]
    k += ["cup1 hasColor blue"]
    check("update replaces a functional value", k.find(["cup1 hasColor ?c"]), [{"c": "blue"}])
    refused("safe_add refuses a contradiction",
            lambda: k.safe_add(["cup1 hasColor green"]), "ContradictionError")
    refused("a bad statement is refused", lambda: k.add(["cup1 isOn"]), "StatementError")

    check("about lists a term's statements",
          ["cup1", "isOn", "table1"] in k.about("cup1", ["johnny"]), True)
    check("details of an instance", k.details("johnny")["type"], "instance")

    k -= ["johnny looksAt cup1"]
    check("retract", k.find(["johnny looksAt ?o"]), [])
    k.clear()
    check("clear empties the models", k.find(["?x rdf:type Human"]), [])

print("pykb: all checks passed")
