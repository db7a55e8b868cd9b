// The reuse approximation of GPOMCP (GPOMCP.md section 5, step 3) for one recorded step: a
// history recorded before new objects were detected is carried into the grown model by
// keeping what it observed of the old objects and adding what the new objects would show.
//
// Theorem 1 of the appendix bounds the value error of a belief built this way by
// gamma * R_max * delta / (1 - gamma), delta the L1 distance to the exact belief; the
// `approximate` mark below is what the solver's estimate of delta counts.
#pragma once

#include "planner/object_search/object_search_model.h"
#include "planner/object_search/world_types.h"

namespace ferret::planner::object_search {

// Extends one recorded, non-terminal step. `s` is the extended state before the step (a state
// of `grown`, whose objects from `first_new` on are the new ones); `o` holds what the step
// observed of the old objects and of the guess. Applies the transition of `action` to `s`;
// keeps the old objects' part of `o` as recorded, except that a guess which is no longer there
// (the target became a new object) is cleared; adds each new object's visible octants from
// there (old objects and the guess occlude them, each other too), with a detection bit drawn
// from `rng` with p_tp / p_fp; applies the log-odds update of the completed `o` to `s`.
//
// Returns whether the step is approximate: whether the grown model, from the same state, would
// have shown any old object or the guess with other octants than `o` records (a new object
// hides some, or a vanished guess no longer hides or shows any). When it returns false and the
// detection bits do not depend on the draws (p_tp = 1, p_fp = 0), `s` and `o` are exactly what
// grown.Step(s, action, ...) produces.
bool ExtendRecordedStep(const ObjectSearchModel& grown, int first_new, Action action,
                        SearchState& s, SearchObservation& o, Rng& rng);

}  // namespace ferret::planner::object_search
