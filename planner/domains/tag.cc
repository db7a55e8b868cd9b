#include "planner/domains/tag.h"

namespace ferret::planner::domains {

Tag::Tag() {
  int c = 0;
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 10; ++x) {
      if (y >= 2 && (x < 5 || x > 7)) continue;
      xs_[static_cast<std::size_t>(c)] = x;
      ys_[static_cast<std::size_t>(c)] = y;
      ++c;
    }
  }
  for (int cell = 0; cell < kCells; ++cell) {
    const int x = X(cell), y = Y(cell);
    const int targets[4] = {CellAt(x, y + 1), CellAt(x, y - 1), CellAt(x + 1, y), CellAt(x - 1, y)};
    for (int d = 0; d < 4; ++d) {
      moves_[static_cast<std::size_t>(cell)][static_cast<std::size_t>(d)] =
          targets[d] >= 0 ? targets[d] : cell;
    }
  }
}

int Tag::CellAt(int x, int y) const {
  if (y < 0 || y > 4 || x < 0 || x > 9) return -1;
  if (y >= 2 && (x < 5 || x > 7)) return -1;
  if (y < 2) return y * 10 + x;
  return 20 + (y - 2) * 3 + (x - 5);
}

Tag::State Tag::SampleInitialState(Rng& rng) const {
  return {static_cast<std::uint8_t>(rng.UniformInt(kCells)),
          static_cast<std::uint8_t>(rng.UniformInt(kCells))};
}

StepOutcome<Tag::Observation> Tag::Step(State& s, Action a, Rng& rng) const {
  StepOutcome<Observation> out;
  if (a == kTag) {
    if (s.robot == s.opponent) {
      out.reward = 10.0;
      out.terminal = true;
      out.observation = kSeen;
      return out;
    }
    out.reward = -10.0;
  } else {
    out.reward = -1.0;
    s.robot = static_cast<std::uint8_t>(Move(s.robot, a));
  }
  // The opponent runs away.
  if (rng.Bernoulli(0.8)) {
    Action away[4];
    int n = 0;
    const int rx = X(s.robot), ry = Y(s.robot), ox = X(s.opponent), oy = Y(s.opponent);
    if (oy >= ry) away[n++] = kNorth;
    if (oy <= ry) away[n++] = kSouth;
    if (ox >= rx) away[n++] = kEast;
    if (ox <= rx) away[n++] = kWest;
    const Action d = away[rng.UniformInt(static_cast<std::uint32_t>(n))];
    s.opponent = static_cast<std::uint8_t>(Move(s.opponent, d));
  }
  out.observation = Observe(s);
  return out;
}

void Tag::LegalActions(const State&, ActionList& out) const {
  for (Action a = 0; a < 5; ++a) out.push_back(a);
}

void Tag::PreferredActions(const State& s, ActionList& out) const {
  if (s.robot == s.opponent) out.push_back(kTag);
}

Action Tag::RolloutAction(const State& s, Rng& rng, bool preferred) const {
  if (preferred && s.robot == s.opponent) return kTag;
  return static_cast<Action>(rng.UniformInt(preferred ? 4 : 5));
}

bool Tag::Reinvigorate(State& s, Action, const Observation& o, Rng& rng) const {
  const int d = static_cast<int>(rng.UniformInt(4));
  s.opponent = static_cast<std::uint8_t>(Move(s.opponent, d));
  return Observe(s) == o;
}

}  // namespace ferret::planner::domains
