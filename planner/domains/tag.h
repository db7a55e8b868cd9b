// Tag (Pineau, Gordon & Thrun 2003): a robot must tag an opponent on the 29-cell map below
// (rows 0-1 are 10 cells wide, rows 2-4 only columns 5-7). The robot knows its own cell; it
// sees the opponent only when they share a cell. The opponent moves away from the robot with
// probability 0.8 (uniformly among the moves that increase its distance along x or y; a
// blocked move leaves it in place) and stays otherwise. Moving costs 1; tagging gives +10 and
// ends the episode when they share a cell, -10 otherwise. Discount 0.95.
//
//   row 4:           . . .
//   row 3:           . . .
//   row 2:           . . .
//   row 1: . . . . . . . . . .
//   row 0: . . . . . . . . . .
#pragma once

#include <array>
#include <cstdint>

#include "planner/model.h"
#include "world/rng.h"

namespace ferret::planner::domains {

class Tag {
 public:
  static constexpr int kCells = 29;
  enum : Action { kNorth = 0, kSouth = 1, kEast = 2, kWest = 3, kTag = 4 };
  static constexpr std::uint8_t kSeen = kCells;  // observation: same cell as the opponent

  struct State {
    std::uint8_t robot = 0;
    std::uint8_t opponent = 0;
  };
  using Observation = std::uint8_t;  // the robot's cell, or kSeen

  Tag();

  int NumActions() const { return 5; }
  double Discount() const { return 0.95; }
  RewardRange Rewards() const { return {-10.0, 10.0}; }
  // Robot and opponent in independent uniform cells.
  State SampleInitialState(Rng& rng) const;
  // The robot knows its own cell: a particle with truth's robot cell and a uniform opponent.
  State SampleBeliefGiven(const State& truth, Rng& rng) const {
    return {truth.robot, static_cast<std::uint8_t>(rng.UniformInt(kCells))};
  }
  StepOutcome<Observation> Step(State& s, Action a, Rng& rng) const;
  void LegalActions(const State&, ActionList& out) const;
  // Tag when they share a cell; no other preference (the opponent is hidden).
  void PreferredActions(const State& s, ActionList& out) const;
  Action RolloutAction(const State& s, Rng& rng, bool preferred) const;
  // Moves the opponent to a random neighbouring cell if that still explains the observation.
  bool Reinvigorate(State& s, Action a, const Observation& o, Rng& rng) const;

  // Cell geometry, for tests.
  int X(int cell) const { return xs_[static_cast<std::size_t>(cell)]; }
  int Y(int cell) const { return ys_[static_cast<std::size_t>(cell)]; }
  // The cell at (x, y), or -1 off the map.
  int CellAt(int x, int y) const;
  // The cell reached from `cell` by a move (itself when blocked).
  int Move(int cell, Action dir) const { return moves_[static_cast<std::size_t>(cell)][dir]; }

 private:
  Observation Observe(const State& s) const { return s.robot == s.opponent ? kSeen : s.robot; }

  std::array<int, kCells> xs_{}, ys_{};
  std::array<std::array<int, 4>, kCells> moves_{};
};

}  // namespace ferret::planner::domains
