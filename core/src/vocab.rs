//! IRIs of the vocabulary spine (docs/reference/vocabulary.md) and the standard
//! vocabularies the core reads, as string constants.
//!
//! Constants are full IRIs so that they can be compared with the `as_str()`
//! of any oxrdf term without allocation; `kb::iri("x")` builds others.

/// The prefixes every SPARQL query may use without declaring them, on the
/// hub's endpoint and in the agent's knowledge base alike, and the ones the
/// hub writes Turtle with. One list, so that a query that works against the
/// robot's KB works unchanged against the hub (a `PREFIX` in the query
/// still overrides any of them).
pub const PREDECLARED_PREFIXES: [(&str, &str); 6] = [
    ("kb", kb::NS),
    ("rdf", rdf::NS),
    ("rdfs", rdfs::NS),
    ("owl", owl::NS),
    ("xsd", xsd::NS),
    ("prov", prov::NS),
];

/// The fleetkb namespace, `kb:`.
pub mod kb {
    /// The namespace IRI.
    pub const NS: &str = "https://w3id.org/fleetkb#";

    macro_rules! terms {
        ($($name:ident = $local:literal;)*) => {
            $(#[doc = concat!("`kb:", $local, "`")]
            pub const $name: &str = concat!("https://w3id.org/fleetkb#", $local);)*
        };
    }

    terms! {
        ACTION = "Action";
        ATOMIC_ACTION = "AtomicAction";
        COMPOSITE_ACTION = "CompositeAction";
        PARAMETER = "Parameter";
        ACTION_STEP = "ActionStep";
        TRIGGER = "Trigger";
        OBJECT_SIGNATURE = "ObjectSignature";
        SHARED_PLAN = "SharedPlan";
        ROLE = "Role";
        PLAN_STEP = "PlanStep";
        SITUATION = "Situation";
        SUCCESS = "Success";
        FAILURE = "Failure";

        SYNONYM = "synonym";
        PARAMETER_PROP = "parameter";
        NAME = "name";
        THEMATIC_ROLE = "thematicRole";
        EXPECTS_TYPE = "expectsType";
        HAS_STEP = "hasStep";
        ORDER = "order";
        INVOKES = "invokes";
        PRECONDITION = "precondition";
        EFFECT = "effect";
        TRIGGER_PROP = "trigger";
        VERB = "verb";
        TARGET = "target";
        DESCRIBES = "describes";
        HAS_ROLE = "hasRole";
        PERFORMED_BY = "performedBy";
        ARGUMENT = "argument";
        DEPENDS_ON = "dependsOn";
        SKILL = "skill";
        PARTICIPANT = "participant";
        OUTCOME = "outcome";

        IS_ON = "isOn";
        IS_IN = "isIn";
        IS_NEXT_TO = "isNextTo";
        IS_VISIBLE = "isVisible";
        LOOKS_AT = "looksAt";
        POINTS_AT = "pointsAt";
        FOCUSES_ON = "focusesOn";
        CAN_REACH = "canReach";
        IS_IN_FRONT_OF = "isInFrontOf";
        IS_BEHIND = "isBehind";
        IS_LEFT_OF = "isLeftOf";
        IS_RIGHT_OF = "isRightOf";
        IS_NEAR = "isNear";
        IS_FAR = "isFar";
    }

    // Object signatures (items module): geometry and perception. The shape
    // classes say "Shape" so that they never clash with object classes such
    // as kb:Box.
    terms! {
        SHAPE = "shape";
        BOX_SHAPE = "BoxShape";
        CYLINDER_SHAPE = "CylinderShape";
        SPHERE_SHAPE = "SphereShape";
        SIZE_X = "sizeX";
        SIZE_Y = "sizeY";
        SIZE_Z = "sizeZ";
        RADIUS = "radius";
        HEIGHT = "height";
        PERCEPTUAL_SIGNATURE_PROP = "perceptualSignature";
        PERCEPTUAL_SIGNATURE = "PerceptualSignature";
        SENSOR = "sensor";
        CODE = "code";
    }

    // Execution and experiences (SPEC section 11): what a situation
    // records of how a skill ran, and what a robot holds.
    terms! {
        GRASP_TYPE = "graspType";
        TOP_GRASP = "topGrasp";
        SIDE_GRASP = "sideGrasp";
        ON_PLATFORM = "onPlatform";
        COLLISION_CHECKS = "collisionChecks";
        IK_SOLVES = "ikSolves";
        PLANNING_TIME = "planningTime";
        MOTION = "motion";
        IS_HOLDING = "isHolding";
        ACTS_ON_OBJECT = "actsOnObject";
        LOCATION = "location";
    }

    // Actions learned by watching (seed 002 III-A, V-B): an action's
    // perceptual definitions, primitive sequences over role variables.
    terms! {
        PERCEPTUAL_DEFINITION = "PerceptualDefinition";
        PRIMITIVE_EVENT = "PrimitiveEvent";
        STATE_FACT = "StateFact";
        ROLE_VARIABLE = "RoleVariable";
        PRIMITIVE = "Primitive";
        MOVING = "moving";
        CONTACT = "contact";
        VISIBLE = "visible";
        DISPLACED = "displaced";
        INSIDE = "inside";
        PERCEIVED_AS = "perceivedAs";
        ROLE_VARIABLE_PROP = "roleVariable";
        VARIABLE_TYPE = "variableType";
        PRIMITIVE_EVENT_PROP = "primitiveEvent";
        EVENT_INDEX = "eventIndex";
        PRIMITIVE_PROP = "primitive";
        FIRST_ROLE = "firstRole";
        SECOND_ROLE = "secondRole";
        HOLDS = "holds";
        ENABLING_STATE = "enablingState";
        RESULTING_STATE = "resultingState";
    }

    /// A `kb:` term from its local name.
    pub fn iri(local: &str) -> String {
        format!("{NS}{local}")
    }
}

/// `rdf:` terms.
pub mod rdf {
    pub const NS: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#";
    pub const TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
    pub const LANG_STRING: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#langString";
}

/// `rdfs:` terms.
pub mod rdfs {
    pub const NS: &str = "http://www.w3.org/2000/01/rdf-schema#";
    pub const LABEL: &str = "http://www.w3.org/2000/01/rdf-schema#label";
    pub const COMMENT: &str = "http://www.w3.org/2000/01/rdf-schema#comment";
    pub const SUB_CLASS_OF: &str = "http://www.w3.org/2000/01/rdf-schema#subClassOf";
    pub const SUB_PROPERTY_OF: &str = "http://www.w3.org/2000/01/rdf-schema#subPropertyOf";
    pub const DOMAIN: &str = "http://www.w3.org/2000/01/rdf-schema#domain";
    pub const RANGE: &str = "http://www.w3.org/2000/01/rdf-schema#range";
    pub const CLASS: &str = "http://www.w3.org/2000/01/rdf-schema#Class";
}

/// `owl:` terms.
pub mod owl {
    pub const NS: &str = "http://www.w3.org/2002/07/owl#";
    pub const CLASS: &str = "http://www.w3.org/2002/07/owl#Class";
    pub const FUNCTIONAL_PROPERTY: &str = "http://www.w3.org/2002/07/owl#FunctionalProperty";
    pub const SYMMETRIC_PROPERTY: &str = "http://www.w3.org/2002/07/owl#SymmetricProperty";
    pub const TRANSITIVE_PROPERTY: &str = "http://www.w3.org/2002/07/owl#TransitiveProperty";
    pub const EQUIVALENT_CLASS: &str = "http://www.w3.org/2002/07/owl#equivalentClass";
    pub const INVERSE_OF: &str = "http://www.w3.org/2002/07/owl#inverseOf";
    pub const OBJECT_PROPERTY: &str = "http://www.w3.org/2002/07/owl#ObjectProperty";
    pub const DATATYPE_PROPERTY: &str = "http://www.w3.org/2002/07/owl#DatatypeProperty";
}

/// `xsd:` terms.
pub mod xsd {
    pub const NS: &str = "http://www.w3.org/2001/XMLSchema#";
    pub const STRING: &str = "http://www.w3.org/2001/XMLSchema#string";
    pub const INTEGER: &str = "http://www.w3.org/2001/XMLSchema#integer";
    pub const BOOLEAN: &str = "http://www.w3.org/2001/XMLSchema#boolean";
    pub const DECIMAL: &str = "http://www.w3.org/2001/XMLSchema#decimal";
    pub const DOUBLE: &str = "http://www.w3.org/2001/XMLSchema#double";
    pub const DATE_TIME: &str = "http://www.w3.org/2001/XMLSchema#dateTime";
}

/// `prov:` terms.
pub mod prov {
    pub const NS: &str = "http://www.w3.org/ns/prov#";
    pub const GENERATED_AT_TIME: &str = "http://www.w3.org/ns/prov#generatedAtTime";
}

/// `sh:` (SHACL) namespace.
pub mod sh {
    pub const NS: &str = "http://www.w3.org/ns/shacl#";
}
