// What the operator CLI prints: session tables, a session's details and the live watch screen
// (the belief map is belief_map.h). Pure functions from protos to text, so that they are testable
// without a server.
#pragma once

#include <string>
#include <vector>

#include "ferret/v1/service.pb.h"

namespace ferret::client::cli {

// Columns ID, STATE, PLANNER, STEPS, OBJECTS, OWNER, AGE, LAST ACTION (wide: + SEED, NEXT SEQ,
// LABELS). `now` in Unix seconds, for the age.
std::string SessionTable(const std::vector<v1::Session>& sessions, bool wide, double now);
// Several lines: identity, state, planner and budget, progress, labels.
std::string SessionDetails(const v1::Session& s, double now);
// "move_base 2 (-0.80, 0.00)", "remove object 3", "declare object 4 (p 0.97)", ...
std::string DescribeAction(const v1::Action& a);
// The watch screen: the session's header and its last steps, newest last.
std::string WatchScreen(const v1::Session& s, const std::vector<v1::SessionEvent>& steps,
                        double now);
std::string StateName(v1::SessionState s);

}  // namespace ferret::client::cli
