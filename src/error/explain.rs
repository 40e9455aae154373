//! The error index: for every code, a title and a plain-text explanation with an example
//! that triggers it and how to fix it.

/// One entry of the error index.
#[derive(Debug)]
pub struct Explanation {
    pub code: &'static str,
    pub title: &'static str,
    pub text: &'static str,
}

/// Every code, sorted by code.
pub const INDEX: &[Explanation] = &[
    Explanation {
        code: "E0001",
        title: "syntax error",
        text: r#"The text cannot be read as aro: a token is not part of the language, a bracket is not
closed, or an expression ends where a value is expected.

Example:
    const band = 3 +/- 0.1

Fix: write what the message suggests; here `3 +- 0.1`."#,
    },
    Explanation {
        code: "E0101",
        title: "module not found",
        text: r#"A `use` line names a module that is neither in the standard library nor a file next to
the model.

Example:
    use stdlib::no_such_module

Fix: correct the module name (`stdlib::units`, `stdlib::components`, `stdlib::mpc`) or the path."#,
    },
    Explanation {
        code: "E0102",
        title: "import cycle",
        text: r#"Two or more files import each other, so none of them can be read first.

Example:
    use "aux/cycle_b.aro"
    const a = 1

Fix: move what both need into a third file that imports neither."#,
    },
    Explanation {
        code: "E0201",
        title: "undefined name",
        text: r#"A name is used that is not declared in this scope or in an imported module (also a
`start` naming a case that is not declared above it).

Example:
    const alpha = 0.05
    const beta = alpa * 2

Fix: correct the spelling, declare the name before use, or import the module that declares it."#,
    },
    Explanation {
        code: "E0202",
        title: "defined twice",
        text: r#"Two declarations in one scope have the same name.

Example:
    const k = 1
    system k {
      state x[1]
      A = [1]
    }

Fix: rename one of them."#,
    },
    Explanation {
        code: "E0203",
        title: "wrong kind of item",
        text: r#"A name refers to an item of another kind than the place needs, such as an uncertainty
set where a system is expected.

Example:
    uncertainty b = box(lower: -1, upper: 1, size: 1)
    controller c = mpc(b, control_horizon: 5, q: [1], w: [1], r: [0])

Fix: pass an item of the kind the message names."#,
    },
    Explanation {
        code: "E0204",
        title: "unknown argument",
        text: r#"A call names an argument that the function or constructor does not have.

Example:
    uncertainty u = box(lower: -1, uper: 1, size: 2)

Fix: use one of the parameter names the message lists."#,
    },
    Explanation {
        code: "E0205",
        title: "missing argument",
        text: r#"A call lacks an argument that the function or constructor needs, or `intersect` is
given fewer than two sets.

Example:
    uncertainty u = bounded_factor(factors: 2, beta: 1, phi0: eye(2),
                                   initial: [1; 1] +- 0.05, error: +- 0.05)

Fix: add the missing argument (here `phi1: ...`)."#,
    },
    Explanation {
        code: "E0206",
        title: "argument given twice",
        text: r#"A call gives the same argument twice.

Example:
    uncertainty u = box(lower: -1, upper: 1, lower: -2, size: 2)

Fix: give each argument once."#,
    },
    Explanation {
        code: "E0207",
        title: "too many arguments",
        text: r#"A call gives more positional arguments than the function takes.

Example:
    system s {
      state x[1]
      input u[1]
      A = [0.9]
      B = [1]
    }
    controller c = mpc(s, 5, 5, [1], [1], [0], 7)

Fix: remove the extra arguments, or name them."#,
    },
    Explanation {
        code: "E0208",
        title: "recursive definition",
        text: r#"The value of a constant depends on itself, directly or through other constants.

Example:
    const a = b + 1
    const b = 2 * a

Fix: break the cycle: give one of them a value that does not use the other."#,
    },
    Explanation {
        code: "E0209",
        title: "unknown field",
        text: r#"A record, component, system or flowsheet block has no field of this name.

Example:
    system s {
      state x[1]
      A = [1]
      C = [1]
    }

Fix: use a field the item has; the message and its help list them."#,
    },
    Explanation {
        code: "E0210",
        title: "system matrix missing",
        text: r#"A system lacks a matrix it needs: `A` always, `B` when it has inputs, `D` when it has
disturbances.

Example:
    system s {
      state x[1]
      input u[1]
      A = [0.9]
    }

Fix: give the matrix, here `B = [1]`."#,
    },
    Explanation {
        code: "E0211",
        title: "value missing",
        text: r#"A parameter or plant signal that needs a value has none, or a plant state's derivative
is never given.

Example:
    plant p {
      state V: m^3
      input F: m^3/h
      der(V) = F
    }

Fix: give the value (`state V: m^3 = 1 m^3`), or the derivative `der(x) = ...` of every state."#,
    },
    Explanation {
        code: "E0212",
        title: "component data incomplete",
        text: r#"A component lacks data that its other data need: a molar mass, or a formation enthalpy
for its heat-capacity data.

Example:
    component X {
      formation_enthalpy = 0 kJ/mol
    }

Fix: add the field the message names, here `molar_mass = 30 g/mol`."#,
    },
    Explanation {
        code: "E0213",
        title: "declaration incomplete",
        text: r#"In a problem, an adjustable variable does not say what it depends on, or an uncertain
parameter does not say which set it belongs to.

Example:
    uncertainty dem = box(lower: 0, upper: 1, size: 3)
    problem p {
      uncertain d[3] in dem
      adjustable y[3]
      minimize sum(y)
    }

Fix: write `adjustable y[3] depends on d`, or `uncertain d[3] in dem`."#,
    },
    Explanation {
        code: "E0214",
        title: "unit without a body",
        text: r#"A unit has neither a Rust implementation nor equations, so nothing computes its outlets.

Example:
    unit Empty {
      inlet feed
      outlet product
    }

Fix: name an implementation (`implementation = "heater"`) or give equations such as
`product.T = feed.T + 5 delta_K`."#,
    },
    Explanation {
        code: "E0215",
        title: "unknown without a guess",
        text: r#"An unknown (`var`) of a unit written in equations has no initial guess for the solver.

Example:
    unit R {
      inlet feed
      outlet product
      var X
      product.T = feed.T
      X == 0.5
    }

Fix: give the guess: `var X = 0.5`."#,
    },
    Explanation {
        code: "E0216",
        title: "result never set",
        text: r#"A unit written in equations declares a result (`output`) that no equation sets.

Example:
    unit U {
      inlet feed
      outlet product
      output loss: W
      product.T = feed.T
    }

Fix: add an equation `loss = ...`, or remove the output."#,
    },
    Explanation {
        code: "E0217",
        title: "study without a flowsheet",
        text: r#"A study does not say which flowsheet it studies.

Example:
    study sweep {
      vary H.T_out from 350 K to 450 K steps 3
    }

Fix: write `study sweep on f { ... }`."#,
    },
    Explanation {
        code: "E0218",
        title: "one of several arguments",
        text: r#"Of a group of arguments exactly one, or one complete alternative, must be given: a feed's
flow or composition, a distribution's spread, a block's mode, a box's limits.

Example:
    uncertainty u = box(lower: -1, size: 2)

Fix: give exactly one of the alternatives the message lists (here `upper: 1` as well)."#,
    },
    Explanation {
        code: "E0219",
        title: "block without a unit",
        text: r#"A flowsheet block is not declared as a call of a unit.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H
    }

Fix: write `block H = Heater(feed: a, product: b, T_out: 400 K)`."#,
    },
    Explanation {
        code: "E0220",
        title: "unknown function or constructor",
        text: r#"A call names a function, set constructor, distribution, thermodynamic form or unit
implementation that does not exist.

Example:
    const m = idenity(2)

Fix: correct the name; the message suggests the closest one when there is one."#,
    },
    Explanation {
        code: "E0221",
        title: "unknown stream",
        text: r#"A port or a setting names a stream that the flowsheet does not declare.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: c, T_out: 400 K)
    }

Fix: declare the stream (`stream c`) or correct the name."#,
    },
    Explanation {
        code: "E0222",
        title: "unknown component",
        text: r#"A composition names a component that is not declared or imported.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {O3: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }

Fix: declare the component, import `stdlib::components`, or correct the name."#,
    },
    Explanation {
        code: "E0223",
        title: "path into a nested flowsheet",
        text: r#"A path `F.x.attr` into a flowsheet used as a block names no stream, block or output of
that flowsheet, or passes through one of its interface streams.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet section {
      inlet feed
      outlet product
      param T_hot: K = 400 K
      stream mid
      block H = Heater(feed: feed, product: mid, T_out: 400 K)
      block C = Heater(feed: mid, product: product, T_out: T_hot)
      heat = H.duty
    }
    flowsheet top {
      stream air = feed(T: 300 K, P: 1 bar, molar_flow: 10 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
      stream out
      block F1 = section(feed: air, product: out, T_hot: 450 K)
      total = F1.H.duty + F1.C.duty
      mid_T = F1.mid.T
      bad = F1.HH.duty
      spec F1.mid.T == 480 K by varying F1.H.T_out within [400 K, 600 K]
    }

Fix: name a stream, block or output that the nested flowsheet declares."#,
    },
    Explanation {
        code: "E0224",
        title: "not a state or result here",
        text: r#"A name is used as a state of a plant or a result of a unit, and is not one.

Example:
    plant p {
      state V: m^3 = 1 m^3
      input F: m^3/h
      der(F) = F
    }

Fix: use a declared state in `der(...)`, or declare the result with `output`."#,
    },
    Explanation {
        code: "E0225",
        title: "index bound twice",
        text: r#"The binders of one expression or constraint bind the same index name twice.

Example:
    problem p {
      var x[2]
      low[i in 1..2, i in 1..2]: x[i] >= i
      minimize sum(x)
    }

Fix: give each binder its own name: `[i in 1..2, j in 1..2]`."#,
    },
    Explanation {
        code: "E0226",
        title: "given twice",
        text: r#"A field of a record, a derivative, a system matrix or vector, a unit result or a case's
quantity is given twice.

Example:
    system s {
      state x[1]
      A = [1]
      A = [0.5]
    }

Fix: give it once."#,
    },
    Explanation {
        code: "E0227",
        title: "more than one objective",
        text: r#"A problem or a study has more than one `minimize` or `maximize`.

Example:
    problem p {
      var x
      x >= 1
      minimize x
      maximize x
    }

Fix: keep one objective; combine goals into one expression if needed."#,
    },
    Explanation {
        code: "E0228",
        title: "unknown stream attribute",
        text: r#"A stream has no attribute of this name, or it belongs to the other kind of stream:
`power` is the only attribute of an energy stream, and material streams have no `power`.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
      t = b.temperature
    }

Fix: use an attribute the stream has (`b.T`, `b.P`, `b.mass_flow`, ...)."#,
    },
    Explanation {
        code: "E0229",
        title: "stream or block without attribute",
        text: r#"A stream or block of a nested flowsheet is named on its own, where a value is needed.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet section {
      inlet feed
      outlet product
      stream mid
      block H = Heater(feed: feed, product: mid, T_out: 400 K)
      block C = Heater(feed: mid, product: product, T_out: 350 K)
    }
    flowsheet top {
      stream air = feed(T: 300 K, P: 1 bar, molar_flow: 10 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
      stream out
      block F1 = section(feed: air, product: out)
      bad = F1.mid
    }

Fix: name one of its attributes: `F1.mid.T`."#,
    },
    Explanation {
        code: "E0230",
        title: "unknown setting",
        text: r#"A settings block (`solver.`, `table.`, a study's settings) has no setting or column of
this name.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
      solver.tolerence = 1e-8
    }

Fix: use one of the settings the message lists, here `solver.tolerance`."#,
    },
    Explanation {
        code: "E0301",
        title: "operand shapes do not fit",
        text: r#"The operands of an operator have shapes that do not fit together: a matrix product of
mismatched sizes, or a sum of a vector and a matrix.

Example:
    const a = [1, 2; 3, 4] * [1; 2; 3]

Fix: make the sizes agree (here a 2-element vector), or index the element you mean."#,
    },
    Explanation {
        code: "E0302",
        title: "index out of range",
        text: r#"An index takes values outside the range of what it indexes.

Example:
    uncertainty dem = box(lower: 0, upper: 1, size: 3)
    problem p {
      uncertain d[3] in dem
      var s[3]
      balance[t in 1..3]: s[t] == s[t-1] + d[t]
      minimize sum(s)
    }

Fix: narrow the loop (`t in 2..3`) or treat the first element on its own."#,
    },
    Explanation {
        code: "E0304",
        title: "matrix or vector of the wrong size",
        text: r#"A matrix or vector has a size that does not fit the system, set or signal it belongs to.

Example:
    system s {
      state x[2]
      input u[1]
      A = [1, 0, 0; 0, 1, 0]
      B = [1; 0]
    }

Fix: give it the size the message states (here `A` is 2 x 2)."#,
    },
    Explanation {
        code: "E0305",
        title: "scalar or vector expected",
        text: r#"A vector or matrix is given where a single number is needed (an objective, a derivative,
a parameter), or a matrix where a vector is needed.

Example:
    problem p {
      var x[2]
      minimize x
    }

Fix: reduce it to a number, e.g. `minimize sum(x)`, or index one element."#,
    },
    Explanation {
        code: "E0306",
        title: "wrong number of indices",
        text: r#"A name is indexed with a different number of indices than it is declared with, or is
declared with more indices than allowed.

Example:
    problem p {
      var x[2, 2]
      x[1] >= 0
      minimize sum(x)
    }

Fix: give one index per dimension: `x[1, 1]`."#,
    },
    Explanation {
        code: "E0307",
        title: "rows of different lengths",
        text: r#"The rows of a matrix literal have different numbers of elements.

Example:
    const m = [1, 2; 3]

Fix: give every row the same number of elements."#,
    },
    Explanation {
        code: "E0308",
        title: "sets of different dimension",
        text: r#"Uncertainty sets, or a set and the parameter that belongs to it, are over different
numbers of parameters.

Example:
    uncertainty w = intersect(box(lower: 0, upper: 1, size: 2), box(lower: 0, upper: 1, size: 3))

Fix: give the sets, and the parameter, one size."#,
    },
    Explanation {
        code: "E0309",
        title: "does not fit the plant",
        text: r#"A controller or a scenario of a simulation has sizes that do not fit the plant: states,
inputs, set-points or disturbances.
Example:
    system s {
      state x[2]
      input u[1]
      A = [0.5, 0; 0, 0.5]
      B = [1; 0]
    }
    controller c = mpc(s, control_horizon: 3, q: [1, 1], w: [1], r: [0; 0])
    plant p = linear(system: s, disturbance: +- 0.1)
    scenario steps = setpoints(times: [0, 10], values: [1; 2])
    simulation run = closed_loop(controllers: [c], plant: p, steps: 20, scenarios: [steps])
Fix: give one value per state in each set-point (here rows of 2)."#,
    },
    Explanation {
        code: "E0310",
        title: "fractions and products differ",
        text: r#"A splitter has a different number of split fractions and product streams.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      stream c, d
      block S = MultiSplitter(feed: a, products: [b, c, d], fractions: [0.5, 0.5])
    }

Fix: give as many fractions as the unit asks for its products (see the message)."#,
    },
    Explanation {
        code: "E0311",
        title: "signal size",
        text: r#"A system signal is a vector and is declared with exactly one size, not with several or
with a binder.

Example:
    system s {
      state x[2, 2]
      A = eye(2)
    }

Fix: declare `state x[4]`."#,
    },
    Explanation {
        code: "E0401",
        title: "unknown unit",
        text: r#"A unit name is not one aro knows.

Example:
    const flow = 2416 kg/hr

Fix: use the unit the message suggests, here `kg/h`."#,
    },
    Explanation {
        code: "E0402",
        title: "dimension mismatch",
        text: r#"Quantities of different dimensions are added, subtracted, compared or put in one matrix.

Example:
    const total = 3 kg + 2 m

Fix: convert one side, or correct the unit that is wrong."#,
    },
    Explanation {
        code: "E0403",
        title: "absolute temperature misuse",
        text: r#"An absolute temperature is used where only a temperature difference makes sense: added to
another, raised to a power, or as a system signal.

Example:
    const t = 300 K + 25 degC

Fix: write the difference with `delta_K` or `delta_degC` (`300 K + 25 delta_degC`)."#,
    },
    Explanation {
        code: "E0404",
        title: "bad exponent",
        text: r#"A quantity with a unit is raised to a power that does not give a unit (a non-rational or
non-constant exponent).

Example:
    const v = (2 m^3) ^ 0.37

Fix: make the base dimensionless first (`(2 m^3 / 1 m^3) ^ 0.37`)."#,
    },
    Explanation {
        code: "E0405",
        title: "dimensionless argument expected",
        text: r#"A function that needs a dimensionless argument (`exp`, `log`) is given a quantity with a
unit.

Example:
    const r = exp(300 K)

Fix: divide by a reference in the same unit: `exp(300 K / 1000 K)`."#,
    },
    Explanation {
        code: "E0406",
        title: "value in the wrong unit",
        text: r#"A value is in another dimension than the one declared for it or required by its place:
a constant, a bound, a derivative, a set or a scenario.

Example:
    const p: kPa = 300 K

Fix: give the value in the declared dimension, or correct the declaration."#,
    },
    Explanation {
        code: "E0407",
        title: "equation sides in different units",
        text: r#"The two sides of a unit equation, a design spec or a calculator are in different
dimensions.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
      spec b.T == 2 bar by varying H.T_out within [350 K, 450 K]
    }

Fix: make both sides the same dimension (here a temperature)."#,
    },
    Explanation {
        code: "E0408",
        title: "energy stream not in a power unit",
        text: r#"An energy stream or port carries a power, so its unit must be one of power.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      stream q: kg
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }

Fix: declare `stream q: W` (or `kW`, `MW`)."#,
    },
    Explanation {
        code: "E0409",
        title: "display unit of another dimension",
        text: r#"A stream-table column or flowsheet output is shown in a unit of another dimension than
its value.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
      table.T = bar
    }

Fix: show it in a unit of its dimension, e.g. `table.T = degC`."#,
    },
    Explanation {
        code: "E0501",
        title: "wrong type of value",
        text: r#"A value of the wrong type for its place: a vector where a number is needed in a builtin,
a string where a number is, something that cannot be indexed or transposed.

Example:
    component X {
      molar_mass = 30 g/mol
      formula = 3
    }

Fix: give a value of the type the message names, here a string: `formula = "CO2"`."#,
    },
    Explanation {
        code: "E0502",
        title: "value out of range",
        text: r#"A number lies outside the range its place allows (a probability or fraction outside
[0, 1], a count below its minimum).

Example:
    uncertainty u = bounded_factor(factors: 2, beta: 1.5, phi0: eye(2), phi1: eye(2),
                                   initial: [1; 1] +- 0.05, error: +- 0.05)

Fix: give a value within the range the message states."#,
    },
    Explanation {
        code: "E0503",
        title: "not a constant",
        text: r#"A value that must be known when the model is checked (a size, a bound, a set limit)
depends on a decision or an uncertain parameter; or an estimate (the solver's first value of a
stream a block computes) mentions a `param`: write numbers there.

Example:
    problem p {
      var x
      var y
      minimize x + y
      x >= [y, 1] * [1; 1]
    }

Fix: use a `const` or a number."#,
    },
    Explanation {
        code: "E0504",
        title: "empty uncertainty set",
        text: r#"An uncertainty set contains no point: its constraints contradict each other.

Example:
    uncertainty w = intersect(box(lower: 0, upper: 1, size: 2), box(lower: 2, upper: 3, size: 2))

Fix: loosen the constraints the message lists so that some value satisfies them all."#,
    },
    Explanation {
        code: "E0505",
        title: "negative value",
        text: r#"A weight, half-width, radius or standard deviation is negative.

Example:
    system s {
      state x[1]
      input u[1]
      A = [0.9]
      B = [1]
    }
    controller c = mpc(s, control_horizon: 3, q: [-1], w: [1], r: [0])

Fix: give a value of zero or more."#,
    },
    Explanation {
        code: "E0506",
        title: "result not a finite number",
        text: r#"Arithmetic on constants gives infinity or no number at all (a division by zero, a number
too large or too small for a 64-bit float, a function outside its domain).

Example:
    const r = 1 / (2 - 2)

Fix: change the operands so that the result is a finite number."#,
    },
    Explanation {
        code: "E0507",
        title: "above the size limit",
        text: r#"A size, a sum, a variable or the loops of a constraint reach beyond the limit aro
handles (for example ten million constraints).

Example:
    problem p {
      var x
      big[i in 1..100000, j in 1..1000]: x >= i + j
      minimize x
    }

Fix: reduce the ranges, or write the model with fewer, larger terms."#,
    },
    Explanation {
        code: "E0508",
        title: "limits not increasing",
        text: r#"Limits or times that must increase do not: a lower end at or above its upper end, or
set-point times out of order.
Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }
    study s on f {
      vary H.T_out from 400 K to 400 K steps 3
    }
Fix: give the lower end first and make the ends differ."#,
    },
    Explanation {
        code: "E0509",
        title: "bounds leave no value",
        text: r#"Bounds with the lower above the upper, or a box whose lower limit exceeds its upper,
leave no feasible value.

Example:
    system s {
      state x[1]
      A = [1]
      x >= 2
      x <= 1
    }

Fix: correct the bounds so that lower <= upper."#,
    },
    Explanation {
        code: "E0510",
        title: "index range of a declaration",
        text: r#"A declared index range is empty or does not start at 1.

Example:
    problem p {
      var x[t in 0..3]
      minimize sum(x)
    }

Fix: declare ranges from 1: `var x[t in 1..4]`."#,
    },
    Explanation {
        code: "E0511",
        title: "horizons",
        text: r#"The horizons of a controller are not whole positive numbers of sampling intervals, or the
prediction horizon is shorter than the control horizon.

Example:
    system s {
      state x[1]
      input u[1]
      A = [0.9]
      B = [1]
    }
    controller c = mpc(s, control_horizon: 10, prediction_horizon: 5, q: [1], w: [1], r: [0])

Fix: give whole numbers of at least 1, with prediction_horizon >= control_horizon."#,
    },
    Explanation {
        code: "E0512",
        title: "unknown option",
        text: r#"A setting takes one of a fixed set of words, and the value given is not one of them.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
      solver.accelerator = aitken
    }

Fix: use one of the options the message lists."#,
    },
    Explanation {
        code: "E0513",
        title: "fractions do not sum to 1",
        text: r#"The mass or mole fractions of a composition do not sum to 1.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 0.7, O2: 0.2})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }

Fix: correct the fractions so that they sum to 1."#,
    },
    Explanation {
        code: "E0514",
        title: "ideal-gas data with a gap",
        text: r#"The temperature ranges of a component's ideal-gas data leave a gap or overlap.

Example:
    component X {
      molar_mass = 30 g/mol
      formation_enthalpy = 0 kJ/mol
      ideal_gas = [shomate(from: 300 K, to: 500 K, coeffs: [29, 0, 0, 0, 0, -8.7, 0, 0]),
                   shomate(from: 600 K, to: 1000 K, coeffs: [29, 0, 0, 0, 0, -8.7, 0, 0])]
    }

Fix: make each range start where the previous one ends."#,
    },
    Explanation {
        code: "E0515",
        title: "distribution undefined",
        text: r#"Distribution parameters that define no distribution (a lognormal mean that is not
positive, a truncation that leaves no probability).
Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }
    study risk on f {
      sample H.T_out ~ lognormal(mean: -1 K, rsd: 10 %)
      report b.T
    }
Fix: give a positive mean, or truncation limits around the distribution's mass."#,
    },
    Explanation {
        code: "E0516",
        title: "bound cut by the factor set",
        text: r#"A box bound of a bounded-factor set reaches farther from its centre than the factors
can reach, so the set would silently be smaller than written.

Example:
    uncertainty u = bounded_factor(factors: 1, beta: 1, phi0: [1], phi1: [1],
                                   initial: [0] +- 50, error: +- 0.1)

Fix: scale `phi0` / `phi1` to reach the bound, or narrow the bound."#,
    },
    Explanation {
        code: "E0517",
        title: "sample time",
        text: r#"A sample time is missing where it is needed (a controller running an ODE plant), or it
is not positive.

Example:
    system s {
      state x[1]
      A = [1]
      sample_time = 0 s
    }

Fix: give a positive `sample_time`."#,
    },
    Explanation {
        code: "E0518",
        title: "cannot linearise",
        text: r#"A plant is linearised that is already linear, an operating point is given for a linear
plant, or its right-hand side cannot be evaluated or differentiated there.

Example:
    system s {
      state x[1]
      input u[1]
      A = [0.9]
      B = [1]
    }
    plant p = linear(system: s, disturbance: +- 0.1)
    system l = linearize(p, state: [0], input: [0], sample_time: 1 s)

Fix: use the linear system itself, or pick an operating point where the plant is smooth."#,
    },
    Explanation {
        code: "E0519",
        title: "not a function",
        text: r#"Something that is not a function is called: a constant, a variable, a constructor inside
an expression, or an expression that is not a name.

Example:
    const k = 2
    const y = k(3)

Fix: call a builtin function, or declare the constructor's result and use its name."#,
    },
    Explanation {
        code: "E0520",
        title: "binder misplaced or missing",
        text: r#"A function that binds no index is given a binder, or `sum` lacks the binder or the
expression to sum.

Example:
    const m = max(i in 1..3, i)

Fix: bind indices only in `sum(i in 1..n, ...)` and constraint labels."#,
    },
    Explanation {
        code: "E0521",
        title: "bad index",
        text: r#"An index is not a whole number, a loop index or a range of constants.

Example:
    const c = [1, 2, 3]
    problem p {
      var x
      x >= c[1.5]
      minimize x
    }

Fix: index with whole numbers, loop indices or ranges `lo..hi`."#,
    },
    Explanation {
        code: "E0522",
        title: "comparison misused",
        text: r#"A comparison is used as a value, or `prob` is given something other than one inequality.

Example:
    const b = (1 < 2) + 1

Fix: use comparisons only as constraints, bounds or the argument of `prob`."#,
    },
    Explanation {
        code: "E0523",
        title: "uncertainty set expected",
        text: r#"An uncertainty set or an interval is expected and something else is given.

Example:
    uncertainty w = 3

Fix: give a set such as `box(lower: -1, upper: 1, size: 1)` or the name of one."#,
    },
    Explanation {
        code: "E0524",
        title: "energy or material stream",
        text: r#"An energy stream is connected to a material port, or a material stream to an energy port.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      stream q: W
      block H = Heater(feed: q, product: b, T_out: 400 K)
    }

Fix: connect material streams to material ports and energy streams (`stream q: W`) to
energy ports."#,
    },
    Explanation {
        code: "E0525",
        title: "stream names expected",
        text: r#"A port or a setting takes stream names (a list for ports of several streams) and is given
something else, or an empty list.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block M = Mixer(feeds: [a, 2], product: b)
    }

Fix: list one or more declared stream names."#,
    },
    Explanation {
        code: "E0526",
        title: "feed or composition form",
        text: r#"A feed or a composition is not written in its form: a stream's value is `feed(...)`, a
composition is a record `{N2: 0.79, O2: 0.21}`.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: [1])
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }

Fix: write the composition as a record of component names and fractions."#,
    },
    Explanation {
        code: "E0527",
        title: "constructor call expected",
        text: r#"A declaration's value, or a part of one, is not the constructor call its place needs (a
set constructor, a distribution, an ideal-gas range `shomate(...)`/`nasa7(...)`).

Example:
    controller c = 5

Fix: write a call of a constructor of that kind, e.g. `controller c = mpc(s, ...)`."#,
    },
    Explanation {
        code: "E0528",
        title: "name expected",
        text: r#"The name of a parameter, attribute, item or unit is expected and something else is given.

Example:
    problem p {
      uncertain d[1] in 3
      var x
      minimize x
    }

Fix: name a declared item of the kind the message says, e.g. `uncertain d[1] in dem` after
`uncertainty dem = box(lower: 0, upper: 1, size: 1)`."#,
    },
    Explanation {
        code: "E0601",
        title: "statement not allowed here",
        text: r#"A statement appears in a kind of block that does not take it.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
      minimize b.T
    }

Fix: move the statement to a block that takes it (an objective belongs in a study or a
problem); the note lists what the block takes."#,
    },
    Explanation {
        code: "E0602",
        title: "unsupported construct",
        text: r#"A construct that aro cannot compile in this place: a builtin applied where it is not
defined, an MPC objective with `worst_case`, or a problem that cannot be lowered.

Example:
    system s {
      state x[2]
      input u[1]
      A = eye(2)
      B = [1; 0]
    }
    uncertainty w = bounded_factor(factors: 2, beta: 1, phi0: eye(2), phi1: eye(2), initial: [1; 1] +- 0.05, error: +- 0.05)
    controller c = aro_mpc(s, w, control_horizon: 3, q: [1, 1], w: [1], r: [0; 0], objective: worst_case)

Fix: write the construct in a supported form; the help says which (here `objective: expected`)."#,
    },
    Explanation {
        code: "E0603",
        title: "wrong declaration form",
        text: r#"An item is declared with the wrong form: systems, problems, flowsheets and units take a
block `{ ... }`; sets, controllers and plants from a library take `= constructor(...)`.

Example:
    uncertainty u {
      lower = -1
    }

Fix: write `uncertainty u = box(lower: -1, upper: 1, size: 1)`."#,
    },
    Explanation {
        code: "E0604",
        title: "no states",
        text: r#"A system or plant declares no states.

Example:
    system s {
      input u[1]
      A = [1]
    }

Fix: declare the states: `state x[1]`."#,
    },
    Explanation {
        code: "E0605",
        title: "value not allowed",
        text: r#"A value is given to something that takes none: a system signal, a plant input or
disturbance, a problem variable, a unit's result.

Example:
    system s {
      state x[1] = 1
      A = [1]
    }

Fix: remove the value; set initial states in a plant or in an uncertainty set."#,
    },
    Explanation {
        code: "E0606",
        title: "stream connected twice",
        text: r#"A stream is produced by two ports, consumed by two ports, or is a feed that a block
also produces.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      stream c
      block H1 = Heater(feed: a, product: b, T_out: 400 K)
      block H2 = Heater(feed: a, product: c, T_out: 400 K)
    }

Fix: give each stream one source and one destination; use a Splitter or Mixer."#,
    },
    Explanation {
        code: "E0607",
        title: "stream not connected",
        text: r#"A declared stream is connected to no block.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b, spare
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }

Fix: connect the stream, or remove its declaration."#,
    },
    Explanation {
        code: "E0608",
        title: "stream without a source",
        text: r#"A stream, or an outlet of a flowsheet, is neither a feed nor produced by a block.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      stream c
      block H = Heater(feed: a, product: b, T_out: 400 K)
      block M = Mixer(feeds: [b, c], product: d)
      stream d
    }

Fix: give the stream feed conditions, or connect it to a block's outlet."#,
    },
    Explanation {
        code: "E0609",
        title: "nested spec sets an inlet",
        text: r#"A design spec or calculator of a flowsheet used as a block varies or sets one of its
inlets, which the enclosing flowsheet supplies.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet section {
      inlet feed = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {N2: 1})
      outlet product
      block H = Heater(feed: feed, product: product, T_out: 400 K)
      spec product.molar_flow == 12 mol/s by varying feed.molar_flow within [1 mol/s, 20 mol/s]
    }
    flowsheet works {
      stream air = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {N2: 1})
      stream out
      block F = section(feed: air, product: out)
    }

Fix: put the spec in the flowsheet that owns the stream, or vary a block parameter instead."#,
    },
    Explanation {
        code: "E0610",
        title: "energy stream at the interface",
        text: r#"A flowsheet's inlets and outlets are streams of material; an energy stream cannot be one.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet section {
      inlet feed
      outlet product
      outlet q: W
      block H = Heater(feed: feed, product: product, T_out: 400 K, heat_out: q)
    }

Fix: keep energy streams inside the flowsheet, and report the power as an output."#,
    },
    Explanation {
        code: "E0611",
        title: "feed conditions not allowed",
        text: r#"Feed conditions are given to a stream that a block makes: an energy stream or an outlet
of the flowsheet.

Example:
    flowsheet f {
      inlet feed
      outlet product = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      block H = Heater(feed: feed, product: product, T_out: 400 K)
    }

Fix: remove the feed conditions; give them to feeds and inlets only."#,
    },
    Explanation {
        code: "E0612",
        title: "equality expected",
        text: r#"A design spec or a residual equation of a unit is not one equality `a == b`.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
      spec b.T <= 480 K by varying H.T_out within [400 K, 600 K]
    }

Fix: write one equality: `spec b.T == 480 K by varying ...`."#,
    },
    Explanation {
        code: "E0613",
        title: "computed quantity set",
        text: r#"A study or calculator varies or sets what the flowsheet computes (a unit's result, a
stream that is not a feed, what a design spec adjusts) or a constant folded where used.
Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }
    study s on f {
      vary H.duty from 1 kW to 2 kW steps 2
      report b.T
    }
Fix: vary a feed condition or a block parameter that sets the mode (here `H.T_out`)."#,
    },
    Explanation {
        code: "E0614",
        title: "robust kind in a study objective",
        text: r#"A flowsheet study's objective takes no robust kind such as `worst_case` or `expected`.
Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }
    study s on f {
      maximize worst_case b.molar_flow
      vary H.T_out within [350 K, 450 K]
    }
Fix: write `maximize b.molar_flow`, or a statistic such as `maximize mean(b.molar_flow)` with
samples."#,
    },
    Explanation {
        code: "E0615",
        title: "constraint expected",
        text: r#"A statement where a constraint is expected is not a comparison.

Example:
    problem p {
      var x
      row: x + 1
      minimize x
    }

Fix: write a comparison: `row: x + 1 >= 0`."#,
    },
    Explanation {
        code: "E0616",
        title: "statistic misused",
        text: r#"A statistic (`mean`, `std`, `quantile`, `prob`) is taken of another statistic, or outside a study.
Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }
    study risk on f {
      minimize std(mean(b.T))
      sample a.molar_flow ~ normal(mean: 1 mol/s, sd: 0.1 mol/s)
    }
Fix: take statistics of per-sample quantities only."#,
    },
    Explanation {
        code: "E0617",
        title: "study plan does not fit",
        text: r#"A study's method, objective, variations and samples do not fit together (an objective
without an optimising method, statistics without samples, `within` in a sweep).
Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 400 K)
    }
    study sweep on f {
      vary H.T_out within [350 K, 450 K]
      report b.T
    }
Fix: follow the help: here `vary H.T_out from 350 K to 450 K steps 3`."#,
    },
    Explanation {
        code: "E0618",
        title: "unit ports",
        text: r#"A unit written in equations declares energy ports, which it cannot have, or has no inlet
(its outlets start as copies of the first inlet).

Example:
    use stdlib::components
    unit U {
      outlet product
      product.T = 300 K
    }

Fix: declare an inlet; compute heat as a result (`output duty: W`) rather than an energy port."#,
    },
    Explanation {
        code: "E0619",
        title: "implemented unit with equations",
        text: r#"A unit with a Rust implementation declares unknowns or equations; the implementation
computes everything.

Example:
    unit H2 {
      implementation = "heater"
      inlet feed
      outlet product
      param T_out: K
      param duty: W
      param dp: Pa = 0 Pa
      product.T = T_out
    }

Fix: remove the equations, or remove the implementation and write the unit in equations."#,
    },
    Explanation {
        code: "E0620",
        title: "residuals and unknowns differ",
        text: r#"A unit written in equations has a different number of residual equations (`==`) and
unknowns (`var`).

Example:
    unit R {
      inlet feed
      outlet product
      var T: K = 800 K
      product.T = T
      product.enthalpy_flow == feed.enthalpy_flow
      T == 800 K
    }

Fix: give one residual equation per unknown."#,
    },
    Explanation {
        code: "E0621",
        title: "equation sets the wrong thing",
        text: r#"An equation `x = ...` of a unit sets something other than an outlet attribute or a
result: an inlet, or an attribute that is not set directly.

Example:
    unit U {
      inlet feed
      outlet product
      feed.T = 300 K
    }

Fix: set outlet attributes (`product.T = ...`) and declared results only."#,
    },
    Explanation {
        code: "E0622",
        title: "unit does not match its implementation",
        text: r#"A unit declared with an implementation has ports, parameters or results that differ
from the implementation's.

Example:
    unit MyHeater {
      implementation = "heater"
      inlet inflow
      outlet product
      param T_out: K
      param duty: W
      param dp: Pa = 0 Pa
    }

Fix: use the implementation's names (here `inlet feed`), as the message lists."#,
    },
    Explanation {
        code: "E0623",
        title: "bound form",
        text: r#"A bound is not a comparison of one signal with constants, or a chained bound does not
have the signal in the middle.

Example:
    system s {
      state x[1]
      A = [1]
      0 <= 1 <= x
    }

Fix: write `x >= 0`, `x <= 1` or `-1 <= x <= 1`."#,
    },
    Explanation {
        code: "E0624",
        title: "qualifier not allowed",
        text: r#"`depends on` is given to something other than an adjustable variable, or an `in` set to
something other than an uncertain parameter.

Example:
    uncertainty dem = box(lower: 0, upper: 1, size: 1)
    problem p {
      var x in dem
      minimize x
    }

Fix: remove the qualifier, or declare the variable `adjustable` / the parameter `uncertain`."#,
    },
    Explanation {
        code: "E0625",
        title: "constraint label binders",
        text: r#"A constraint label is followed by brackets that do not hold binders.

Example:
    problem p {
      var x[2]
      low[2]: x[1] >= 0
      minimize sum(x)
    }

Fix: write binders: `low[i in 1..2]: x[i] >= 0`, or a plain label `low: ...`."#,
    },
    Explanation {
        code: "E0626",
        title: "nothing to run",
        text: r#"A command needs an item the model does not declare: `solve` a controller or problem,
`export` an aro-MPC controller, `simulate` a simulation, `run` anything at all (an empty file,
or one of comments or components alone, runs nothing).

Example:
    const a = 1
    // aro simulate model.aro

Fix: declare the item the command runs, or use `aro check`."#,
    },
    Explanation {
        code: "E0627",
        title: "controller cannot be formulated",
        text: r#"An aro-MPC controller cannot be formulated from its system and uncertainty set.

Example:
    // reported by `aro solve` or `aro export` for an aro_mpc controller whose system and
    // bounded-factor set do not fit together

Fix: give the controller a bounded-factor set that matches its system."#,
    },
    Explanation {
        code: "E0628",
        title: "not affine",
        text: r#"A robust program must be affine in the uncertain parameters and linear in the decisions:
a product of two decisions, of two uncertain terms, or a nonlinear function of them is not.

Example:
    problem q {
      var x
      var y
      area: x * y >= 1
      minimize x + y
    }

Fix: reformulate with products of a decision and a constant or an uncertain parameter only."#,
    },
    Explanation {
        code: "E0629",
        title: "constraint form",
        text: r#"A constraint form that is not convex or not allowed here: `!=` in a problem, an equality
in a study.

Example:
    problem p {
      var x
      x != 3
      minimize x
    }

Fix: write `<=`, `>=` or `==` (in a study, an inequality)."#,
    },
    Explanation {
        code: "E0630",
        title: "set of the wrong kind",
        text: r#"An uncertainty set of a kind this place does not take: a plant disturbance must be a box
or an interval, a bounded-factor set belongs to an aro-MPC controller and cannot be
intersected.

Example:
    uncertainty f = bounded_factor(factors: 1, beta: 1, phi0: [1], phi1: [1], initial: [0] +- 0.5, error: +- 0.1)
    problem p {
      uncertain d[1] in f
      var x
      x >= d[1]
      minimize x
    }

Fix: use a box, budget, ellipsoid or polyhedron set here."#,
    },
    Explanation {
        code: "E0701",
        title: "robust program infeasible",
        text: r#"A robust controller or problem has no solution: no decision satisfies every constraint
for every value in the uncertainty set.

Example:
    uncertainty dem = box(lower: 0, upper: 10, size: 1)
    problem p {
      uncertain d[1] in dem
      var x
      x <= 1
      x >= d[1]
      minimize x
    }
    // aro solve model.aro

Fix: loosen constraints or shrink the set; the notes name the constraints in conflict."#,
    },
    Explanation {
        code: "E0702",
        title: "solver stopped",
        text: r#"The conic solver stopped without an answer (iteration limit, numerical trouble).

Example:
    // reported by `aro solve` for a badly scaled problem

Fix: rescale the model (units near the magnitudes involved), or loosen the tolerances."#,
    },
    Explanation {
        code: "E0703",
        title: "certificate failed",
        text: r#"A solution violates a robust constraint when it is checked over the uncertainty sets
directly, so the counterpart was not exact enough.

Example:
    // reported by `aro certify model.aro`

Fix: tighten the solver tolerance or choose another formulation."#,
    },
    Explanation {
        code: "E0704",
        title: "simulation failed",
        text: r#"A simulation could not be run: a controller step failed, or the plant could not be
integrated.

Example:
    // reported by `aro simulate` when a controller has no feasible move

Fix: check the scenario and bounds named in the message."#,
    },
    Explanation {
        code: "E0705",
        title: "benchmark point failed",
        text: r#"A benchmark point could not be timed.

Example:
    // reported by `aro bench`

Fix: see the message for the point and the cause."#,
    },
    Explanation {
        code: "E0706",
        title: "flowsheet did not converge",
        text: r#"A flowsheet did not converge, or a unit of it could not be computed.

Example:
    use stdlib::components
    use stdlib::units
    flowsheet f {
      stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
      stream b
      block H = Heater(feed: a, product: b, T_out: 10000 K)
    }
    // aro run model.aro

Fix: give feasible conditions, better tear guesses, or more iterations."#,
    },
    Explanation {
        code: "E0707",
        title: "counterpart too large",
        text: r#"A robust counterpart is estimated to need more memory than the limit allows.

Example:
    // an aro_mpc controller with a very long horizon, reported by `aro solve`

Fix: shorten the horizon as the message suggests, or raise `--memory-limit`."#,
    },
    Explanation {
        code: "E0801",
        title: "result cannot be written",
        text: r#"A result could not be serialised or written.

Example:
    // reported by `aro solve --json` when a result holds no finite number to write

Fix: write to a folder that exists and is writable."#,
    },
    Explanation {
        code: "E0802",
        title: "study interrupted",
        text: r#"A study was stopped by SIGINT (Ctrl-C) or SIGTERM before its end. The solves under way
finished and every finished chunk is in the study's records file; the run exits with 130
(SIGINT) or 143 (SIGTERM). A second signal ends the program at once.

Example:
    // aro run models/acid.aro, then Ctrl-C during `profit_spread`

Fix: run the same command again: the study resumes from its records file (a search retraces
its path through the recorded points) and gives the same files as a run that was never
interrupted."#,
    },
    Explanation {
        code: "W0403",
        title: "absolute temperature in a product",
        text: r#"Warning: an absolute temperature in kelvin is multiplied by a quantity per kelvin, which
usually means a temperature difference was meant (sensible heat).

Example:
    const m = 2 kg
    const cp = 4.18 kJ/(kg K)
    const T = 300 K
    const Q = m * cp * T

Fix: multiply by a difference (`T - 273.15 K`, or a `delta_K` value)."#,
    },
    Explanation {
        code: "W0502",
        title: "scenario outside the plant's bounds",
        text: r#"Warning: a scenario holds a disturbance outside the bounds the plant gives it.

Example:
    plant tank {
      state V: m^3 = 1 m^3
      input F: m^3/h
      disturbance Fh: m^3/h
      0.05 m^3/h <= Fh <= 0.15 m^3/h
      der(V) = Fh - F
    }
    system lin = linearize(tank, state: [1 m^3], input: [0.1 m^3/h], disturbance: [0.1 m^3/h], sample_time: 0.5 h)
    controller c = mpc(lin, control_horizon: 3, q: [1 m^-6], w: [1 h^2/m^6], r: [0 m^3])
    scenario high = constant(value: [0.3 m^3/h])
    simulation run = closed_loop(controllers: [c], plant: tank, steps: 20, scenarios: [high],
                                 operating_state: [1 m^3], operating_input: [0.1 m^3/h],
                                 operating_disturbance: [0.1 m^3/h])

Fix: keep scenarios within the plant's disturbance bounds, or widen the bounds."#,
    },
    Explanation {
        code: "W0601",
        title: "input without authority",
        text: r#"Warning: the bounds of an input are equal, so the controller cannot move it.

Example:
    system s {
      state x[1]
      input u[1]
      A = [1]
      B = [1]
      0 <= u <= 0
    }

Fix: widen the bounds, or remove the input."#,
    },
    Explanation {
        code: "W0708",
        title: "search rejected failed candidates",
        text: r#"Warning: a search finished, but the flowsheet could not be solved at some of the candidate
points it tried (a unit asked for something it cannot do in some sample, or a solve did not
converge). The search counted those candidates infeasible; its optimum converged in every
sample. The study's report lists the failed points and samples with their inputs.

Example:
    // reported by `aro run` for a study with an objective

Fix: nothing, if the failed candidates are physically impossible operating points; otherwise
narrow the `vary` bounds or give better first values, so that the search sees every candidate."#,
    },
];

/// The explanation of `code` (such as "E0601" or "W0403"), if there is one.
pub fn explain(code: &str) -> Option<&'static Explanation> {
    INDEX
        .binary_search_by(|e| e.code.cmp(code))
        .ok()
        .map(|i| &INDEX[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorted_and_complete() {
        assert!(INDEX.windows(2).all(|w| w[0].code < w[1].code));
        for e in INDEX {
            assert!(e.text.lines().count() <= 30, "{}", e.code);
        }
        assert_eq!(explain("E0601").map(|e| e.code), Some("E0601"));
        assert!(explain("E9999").is_none());
    }
}
