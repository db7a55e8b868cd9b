// The commit protocol of ServerSession (server_session.h, "The commitment"): a step is stored
// before its reply leaves, with its snapshot, or with its redo record only (written while its
// search finishes when it can be), and a failed write rolls the domain back to the store.
#include <chrono>
#include <cmath>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "server/convert/plan_stats_convert.h"
#include "server/session/observation_packing.h"
#include "server/session/redo_record.h"
#include "server/session/server_session.h"
#include "server/session/step_record.h"

namespace ferret::server {

namespace os = planner::object_search;

std::optional<std::uint64_t> ServerSession::CommitIntent(
    const planner::StopCondition::CommitPoint& point, double elapsed, const StepContext& ctx,
    StepInFlight& step) {
  const double left = point.seconds_left;
  std::uint64_t total = point.max_simulations;
  if (std::isfinite(left)) {
    // What the search will still run at its recent rate (its whole run's, belief update
    // included, without one), with a margin: searches slow down as their trees grow, and a
    // count run past the deadline delays the reply.
    const double rate = point.recent_rate > 0.0 ? point.recent_rate
                                                : static_cast<double>(point.simulations) / elapsed;
    if (point.simulations < 16 || !(rate > 0.0)) return std::nullopt;
    total = std::min(total, point.simulations + static_cast<std::uint64_t>(rate * left * 0.8));
  } else if (total == planner::StopCondition::kUnlimited) {
    return std::nullopt;
  }
  // The planning a restore would re-execute: to the deadline, or, for a count without one,
  // that count at the session's last rate (none yet: no commitment, the step is stored after
  // its search, with a snapshot when it ran too long).
  double planned = elapsed + left;
  if (!std::isfinite(left)) {
    const double rate = last_plan_rate_.load(std::memory_order_relaxed);
    if (!(rate > 0.0)) return std::nullopt;
    planned = elapsed + static_cast<double>(total - point.simulations) / rate;
  }
  if (redo_log_.Seconds() + planned + step.perception_seconds > ctx.redo_limit_seconds) {
    return std::nullopt;
  }
  step.intent_simulations = total;
  // Encoded on the store's thread: the search goes on meanwhile.
  step.intent = PostIntent(
      step.sequence, [&step, total] { return RedoBytes(step, total, step.pending_override); },
      step.queue_seconds, *ctx.writer, ctx.metrics, ctx.commit_lead);
  step.intent_posted.store(true);
  return total;
}

absl::StatusOr<std::string> ServerSession::RedoBytes(const StepInFlight& step,
                                                     std::uint64_t simulations,
                                                     const v1::Action& override_action) {
  RedoRecord redo;
  redo.simulations = simulations;
  redo.override_action = override_action;
  redo.removed_object = step.removed_object;
  redo.perception_seconds = step.perception_seconds;
  if (step.frame_write.valid()) {
    // Posted before the record (to the frame writer, or to the same writer); the record may
    // be stored only after it.
    if (absl::Status stored = step.frame_write.get(); !stored.ok()) return stored;
    return EncodeRedoWithoutObservation(redo);
  }
  redo.observation = *step.observation;
  return EncodeRedo(redo);
}

std::shared_future<absl::Status> ServerSession::PostFrame(std::uint64_t sequence,
                                                          const v1::Observation& observation,
                                                          StoreWriter& writer,
                                                          LatencyRecorder* metrics) {
  return writer
      .Post([this, sequence, &observation, metrics]() -> absl::Status {
        const auto start = std::chrono::steady_clock::now();
        absl::Status stored = store_->SaveFrame(id_, sequence, PackObservation(observation));
        if (metrics != nullptr) {
          metrics->Record(
              "frame_write",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
              !stored.ok());
        }
        return stored;
      })
      .share();
}

void ServerSession::Withdraw(StepInFlight& step) {
  // A copy another replica took over is stale: nothing of it is put back (the store is that
  // replica's now), and the registry drops it at its next lookup.
  const absl::Status back = store_->Holds(id_) ? RollBack() : absl::OkStatus();
  step.rolled_back = true;
  {
    absl::MutexLock lock(&mu_);
    planning_ = false;
  }
  if (!back.ok()) {
    spdlog::error("session {}: rollback failed: {}", id_, std::string(back.message()));
  }
}

absl::Status ServerSession::FailCommit(StepInFlight& step, const absl::Status& why) {
  spdlog::error("session {}: step {} not committed: {}", id_, step.sequence,
                std::string(why.message()));
  Withdraw(step);
  return absl::UnavailableError(fmt::format(
      "the step could not be stored ({}); nothing changed, resend it", std::string(why.message())));
}

absl::StatusOr<v1::StepReply> ServerSession::Commit(const StepContext& ctx, StepInFlight& st) {
  const os::SessionStep& result = *st.result;
  const os::ActionChoice& choice = st.applied.choice;
  StoredSession& row = st.row;
  // The stored row already counts a step stored with its redo record; otherwise this one does.
  const std::uint64_t action_id = row.next_action_id;
  if (!st.intent_stored) {
    row.next_sequence = st.sequence + 1;
    row.next_action_id += 1;
    row.steps = static_cast<std::uint32_t>(domain_->steps());
    row.pending_override.clear();
  }
  v1::StepReply reply =
      ToStepReply(id_, *domain_, st.sequence, action_id, choice, st.applied.overridden, result,
                  st.queue_seconds, st.budget.seconds, st.budget.simulations);
  reply.mutable_stats()->set_perception_seconds(st.perception_seconds);
  reply.mutable_stats()->set_perception_queue_seconds(st.perception_queue_seconds);
  StoredStep step;
  step.sequence = st.sequence;
  step.completed_at = UnixNow();
  step.observation = ObservationSummary(*st.measurement, result, domain_config_->workspace);
  step.action = domain_->ActionName(choice);
  step.reward = domain_config_->options.model.reward_step;
  step.planning_seconds = result.plan.elapsed_seconds;
  step.queue_seconds = st.queue_seconds;
  step.reply = reply.SerializeAsString();
  const std::size_t detected = st.measurement->objects.size();

  if (result.plan.elapsed_seconds > 0.0 && result.plan.simulations > 0) {
    last_plan_rate_.store(
        static_cast<double>(result.plan.simulations) / result.plan.elapsed_seconds,
        std::memory_order_relaxed);
  }
  // What a restore spends again on this step when it re-executes it.
  const double redo_seconds = step.planning_seconds + st.perception_seconds;
  if (st.intent_stored) {
    // Stored already; the complete row follows the reply, off its path. A search cancelled
    // after its count was committed (a close, a resend with another budget, the drain's end)
    // ran fewer simulations than its record says: the record of what ran replaces it before
    // the reply, so that a restore re-executes this search.
    // Otherwise the complete row leaves the stored record as it is (step.redo empty).
    const bool cut_short =
        st.intent_simulations && result.plan.simulations != *st.intent_simulations;
    if (cut_short) {
      auto redo = RedoBytes(st, result.plan.simulations, st.pending_override);
      if (!redo.ok()) return FailCommit(st, redo.status());
      step.redo = *std::move(redo);
      const absl::Status fixed =
          PostStepWrite(step, false, ctx.log_writer != nullptr ? *ctx.log_writer : *ctx.writer,
                        ctx.metrics)
              .get();
      if (!fixed.ok()) return FailCommit(st, fixed);
      spdlog::info("session {}: step {} cut short at {} of {} committed simulations", id_,
                   st.sequence, result.plan.simulations, *st.intent_simulations);
    }
    st.committed = true;
    redo_log_.Append(st.sequence, redo_seconds, ctx.redo_limit_seconds);
    {
      absl::MutexLock lock(&mu_);
      planning_ = false;
      row_.updated_at = step.completed_at;
      if (choice.done) {
        row_.state = v1::SESSION_STATE_DONE;
        row_.outcome = OutcomeOf(choice);
      }
      PublishLocked(reply, detected, result);
    }
    if (!cut_short) {
      PostCompletion(std::move(step), ctx.log_writer != nullptr ? *ctx.log_writer : *ctx.writer,
                     ctx.metrics);
    }
    return reply;
  }

  if (choice.done) {
    row.state = v1::SESSION_STATE_DONE;
    row.outcome = OutcomeOf(choice);
  }
  row.updated_at = step.completed_at;
  // Deferred snapshot when re-executing the step is exact and cheap enough (file comment).
  const bool deferred = st.may_redo && !result.plan.rollout_cut &&
                        redo_log_.Seconds() + redo_seconds <= ctx.redo_limit_seconds;
  const auto snapshot_start = std::chrono::steady_clock::now();
  std::optional<world::PageString> snapshot;
  if (deferred) {
    auto redo = RedoBytes(st, result.plan.simulations,
                          st.applied.overridden ? st.pending_override : v1::Action());
    if (!redo.ok()) return FailCommit(st, redo.status());
    step.redo = *std::move(redo);
  } else {
    snapshot = SnapshotBytes(nullptr);
  }
  absl::MutexLock row_lock(&row_write_mu_);
  {
    // An operator may have paused meanwhile: keep that unless the search ended.
    absl::MutexLock lock(&mu_);
    if (row_.state == v1::SESSION_STATE_PAUSED && row.state != v1::SESSION_STATE_DONE) {
      row.state = v1::SESSION_STATE_PAUSED;
    }
  }
  const auto store_start = std::chrono::steady_clock::now();
  const absl::Status stored = store_->CommitStep(
      row, step,
      snapshot ? std::optional<std::string_view>(*snapshot) : std::optional<std::string_view>());
  if (ctx.metrics) {
    const auto store_end = std::chrono::steady_clock::now();
    ctx.metrics->Record(deferred ? "redo_record" : "snapshot",
                        std::chrono::duration<double>(store_start - snapshot_start).count());
    ctx.metrics->Record("store_commit",
                        std::chrono::duration<double>(store_end - store_start).count(),
                        !stored.ok());
  }
  if (!stored.ok()) return FailCommit(st, stored);

  st.committed = true;
  if (deferred) {
    redo_log_.Append(st.sequence, redo_seconds, ctx.redo_limit_seconds);
  } else {
    redo_log_.Clear(ctx.redo_limit_seconds);
  }
  absl::MutexLock lock(&mu_);
  planning_ = false;
  row_ = row;
  PublishLocked(reply, detected, result);
  return reply;
}

std::future<absl::Status> ServerSession::PostIntent(
    std::uint64_t sequence, std::function<absl::StatusOr<std::string>()> redo, double queue_seconds,
    StoreWriter& writer, LatencyRecorder* metrics, CommitLead* lead) {
  StoredStep step;
  step.sequence = sequence;
  step.completed_at = UnixNow();
  step.reward = domain_config_->options.model.reward_step;
  step.queue_seconds = queue_seconds;
  return PostStepWrite(std::move(step), true, writer, metrics, lead, std::move(redo));
}

void ServerSession::PostCompletion(StoredStep step, StoreWriter& writer, LatencyRecorder* metrics) {
  // Not waited for: the redo record stored before the reply is what a restore needs; a lost
  // completion is rebuilt by the restore (Restore).
  (void)PostStepWrite(std::move(step), false, writer, metrics);
}

std::future<absl::Status> ServerSession::PostStepWrite(
    StoredStep step, bool counts_step, StoreWriter& writer, LatencyRecorder* metrics,
    CommitLead* lead, std::function<absl::StatusOr<std::string>()> make_redo) {
  {
    absl::MutexLock lock(&mu_);
    ++pending_writes_;
  }
  const auto posted = std::chrono::steady_clock::now();
  return writer.Post([this, step = std::move(step), counts_step, metrics, lead, posted,
                      make_redo = std::move(make_redo)]() mutable -> absl::Status {
    const auto start = std::chrono::steady_clock::now();
    absl::Status stored;
    if (make_redo) {
      auto redo = make_redo();
      if (redo.ok()) {
        step.redo = *std::move(redo);
      } else {
        stored = redo.status();
      }
    }
    if (stored.ok()) {
      absl::MutexLock row_lock(&row_write_mu_);
      StoredSession row;
      {
        absl::MutexLock lock(&mu_);
        row = row_;
      }
      if (counts_step) {
        row.next_sequence = step.sequence + 1;
        row.next_action_id += 1;
        row.steps += 1;
        row.pending_override.clear();
        row.updated_at = step.completed_at;
      }
      stored = store_->CommitStep(row, step, std::nullopt);
      if (stored.ok() && counts_step) {
        absl::MutexLock lock(&mu_);
        row_ = row;
      }
    }
    if (!stored.ok() && !counts_step) {
      spdlog::warn("session {}: step {} row not completed (a restore completes it): {}", id_,
                   step.sequence, std::string(stored.message()));
    }
    if (metrics != nullptr) {
      metrics->Record(
          counts_step ? "redo_intent" : "step_completion",
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
          !stored.ok());
    }
    if (lead != nullptr && stored.ok()) {
      lead->Record(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - posted).count());
    }
    WriteDone();
    return stored;
  });
}

void ServerSession::WriteDone() {
  absl::MutexLock lock(&mu_);
  --pending_writes_;
}

}  // namespace ferret::server
