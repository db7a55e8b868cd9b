#include "planner/object_search/history_extension.h"

namespace ferret::planner::object_search {

bool ExtendRecordedStep(const ObjectSearchModel& grown, int first_new, Action action,
                        SearchState& s, SearchObservation& o, Rng& rng) {
  const ModelOptions& mo = grown.options();
  bool terminal = false;
  grown.Transition(s, action, &terminal);
  // Would the grown model have shown the old objects and the guess otherwise? Masks decide:
  // given a non-empty mask, a detection bit is drawn with the same odds in both models.
  bool approximate = false;
  for (int j = 0; j < first_new && !approximate; ++j) {
    approximate = grown.VisibleOctants(s, j) != o.Mask(j);
  }
  if (!approximate) approximate = grown.VisibleOctants(s, kGuess) != o.Mask(kGuess);
  // A particle whose target became a new object has no guessed object any more.
  if (!grown.GuessPresent(s)) o.Clear(kGuess);
  // The new objects as seen from there, the old objects (and the guess) occluding them.
  for (int j = first_new; j < grown.num_objects(); ++j) {
    const std::uint32_t mask = grown.VisibleOctants(s, j);
    if (mask == 0) continue;
    const double p = s.target == j ? mo.detection_true_positive : mo.detection_false_positive;
    o.Set(j, mask, grown.DetectorSees(mask) && rng.Bernoulli(p * grown.DetectionScale(s, j)));
  }
  grown.ApplyObservation(s, o);
  return approximate;
}

}  // namespace ferret::planner::object_search
