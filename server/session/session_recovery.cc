// Recovery of ServerSession: the snapshot of a session, its restore from the store (the last
// snapshot and the steps after it re-executed from their redo records), the rollback of a step
// that could not be stored, and the background checkpoint.
#include <chrono>
#include <deque>
#include <limits>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "server/convert/plan_stats_convert.h"
#include "server/convert/sensor_frame_convert.h"
#include "server/session/redo_record.h"
#include "server/session/server_session.h"
#include "server/session/session_snapshot.h"
#include "server/session/step_record.h"
#include "server/store/snapshot_codec.h"

namespace ferret::server {

namespace os = planner::object_search;

absl::StatusOr<std::unique_ptr<ServerSession>> ServerSession::Restore(
    StoredSession row, SessionStore* store, const PerceptionSetup& setup,
    double restore_limit_seconds) {
  auto config = std::make_shared<v1::SessionConfig>();
  std::unique_ptr<const DomainConfig> domain;
  std::string failure = row.failure;
  if (!config->ParseFromString(row.config)) {
    if (failure.empty()) failure = "its stored config does not parse";
  } else if (failure.empty() && row.state != v1::SESSION_STATE_CLOSED) {
    // The limits of the time it was created: only what the planner's types impose applies.
    auto converted = FromProto(*config, InputLimits::Restored());
    if (converted.ok()) {
      domain = std::make_unique<const DomainConfig>(*std::move(converted));
    } else {
      failure = fmt::format("its config: {}", std::string(converted.status().message()));
    }
  }
  if (failure.empty() && row.restore_attempts >= kRestoreAttempts) {
    failure = fmt::format(
        "servers stopped while restoring it {} times (re-executing its steps crashed, or the "
        "replicas taking it over were killed); it is not tried again",
        row.restore_attempts);
  }
  // A closed session has nothing to restore: it comes back closed, whatever failed before
  // its close (its row keeps why).
  if (!failure.empty() && row.state != v1::SESSION_STATE_CLOSED) {
    return Failed(std::move(row), store, setup, failure);
  }
  const std::uint32_t attempts = row.restore_attempts;
  row.restore_attempts = 0;  // as a finished restore leaves it
  if (row.state == v1::SESSION_STATE_PLANNING || row.state == v1::SESSION_STATE_RESTORING) {
    row.state = v1::SESSION_STATE_WAITING;
  }
  // A closed session keeps only what describes it, as Close leaves it.
  const bool closed = row.state == v1::SESSION_STATE_CLOSED;
  std::unique_ptr<ServerSession> session(new ServerSession(
      row, closed ? nullptr : std::move(config), std::move(domain), store, setup));
  auto last = store->LoadLastStep(row.id);
  if (!last.ok()) return last.status();
  // A last step without its reply was stored with its redo record only (the commitment).
  const bool incomplete = last->has_value() && (*last)->action.empty();
  if (last->has_value() && !incomplete) {
    v1::StepReply reply;
    if (!reply.ParseFromString((*last)->reply)) {
      return Failed(std::move(row), store, setup, "its last stored reply does not parse");
    }
    absl::MutexLock lock(&session->mu_);
    if (closed) {  // kept as Close keeps them: serialized
      session->closed_reply_ = (*last)->reply;
      reply.action().SerializeToString(&session->closed_action_);
      session->closed_belief_ = reply.belief();
    } else {
      session->last_action_ = reply.action();
      session->last_reply_ = std::move(reply);
    }
  }
  if (closed) return session;
  // The attempt is counted before it: a crash while re-executing must not repeat at every
  // start. A replica killed or paused while taking the session over counts as one too, so a
  // few are allowed before the session is failed.
  if (attempts > 0) {
    spdlog::warn("session {}: restore attempt {} of {} (the last one stopped unfinished)", row.id,
                 attempts + 1, kRestoreAttempts);
  }
  StoredSession marked = row;
  marked.restore_attempts = attempts + 1;
  if (absl::Status s = store->UpdateSession(marked); !s.ok()) return s;
  std::vector<RebuiltStep> rebuilt;
  absl::Status loaded;
  {
    const DomainLock domain_lock(*session);
    loaded = session->LoadFromStore(&rebuilt, restore_limit_seconds);
    if (loaded.ok() && static_cast<std::uint32_t>(session->domain_->steps()) != row.steps) {
      loaded = absl::DataLossError(fmt::format("the store holds {} steps, its row says {}",
                                               session->domain_->steps(), row.steps));
    }
  }
  if (!loaded.ok()) {
    session.reset();
    return Failed(std::move(row), store, setup, std::string(loaded.message()));
  }
  if (absl::Status s = store->UpdateSession(row); !s.ok()) return s;  // the mark cleared
  if (incomplete && (rebuilt.empty() || rebuilt.back().row.sequence != (*last)->sequence)) {
    // Its complete row failed to be written and a snapshot covers it (checkpoints wait for
    // the rows being written): the belief is whole, only a resend of that step cannot be
    // answered again.
    spdlog::warn("session {}: step {} has no stored reply; a resend of it is refused", row.id,
                 (*last)->sequence);
  }
  session->CompleteRebuiltSteps(rebuilt);
  const DomainLock domain_lock(*session);
  absl::MutexLock lock(&session->mu_);
  session->RefreshBeliefLocked();
  return session;
}

std::unique_ptr<ServerSession> ServerSession::Failed(StoredSession row, SessionStore* store,
                                                     const PerceptionSetup& setup,
                                                     const std::string& why) {
  spdlog::error(
      "session {} not restored: {}; it is failed (steps refused, CloseSession closes "
      "it, its step log is kept)",
      row.id, why);
  row.state = v1::SESSION_STATE_FAILED;
  row.restore_attempts = 0;
  row.failure = why;
  if (absl::Status s = store->UpdateSession(row); !s.ok()) {
    spdlog::warn("session {}: failure not stored: {}", row.id, std::string(s.message()));
  }
  return std::unique_ptr<ServerSession>(
      new ServerSession(std::move(row), nullptr, nullptr, store, setup));
}

void ServerSession::CompleteRebuiltSteps(const std::vector<RebuiltStep>& rebuilt) {
  if (rebuilt.empty()) return;
  absl::MutexLock row_lock(&row_write_mu_);
  absl::MutexLock lock(&mu_);
  const RebuiltStep& newest = rebuilt.back();
  if (newest.row.sequence + 1 == row_.next_sequence) {
    last_reply_ = newest.reply;
    last_action_ = newest.reply.action();
    if (newest.done) {
      row_.state = v1::SESSION_STATE_DONE;
      row_.outcome = newest.outcome;
    }
  }
  for (const RebuiltStep& step : rebuilt) {
    if (absl::Status s = store_->CommitStep(row_, step.row, std::nullopt); !s.ok()) {
      spdlog::warn("session {}: step {} row not completed: {}", id_, step.row.sequence,
                   std::string(s.message()));
      continue;
    }
    spdlog::info("session {}: step {} completed from its redo record ({})", id_, step.row.sequence,
                 step.row.action);
  }
}

absl::Status ServerSession::RollBack() { return LoadFromStore(); }

absl::Status ServerSession::LoadFromStore(std::vector<RebuiltStep>* incomplete,
                                          double limit_seconds) {
  if (!domain_config_) {
    return absl::FailedPreconditionError(fmt::format("session {} is not stepped any more", id_));
  }
  const auto start = std::chrono::steady_clock::now();
  auto stored = store_->LoadSnapshot(id_);
  if (!stored.ok()) return stored.status();
  std::uint64_t after = 0;
  std::string perception_state;
  std::unique_ptr<os::SearchSession> search;
  std::uint64_t seed = 0;
  std::uint64_t next_action_id = 0;
  {
    absl::MutexLock lock(&mu_);
    seed = row_.seed;
    next_action_id = row_.next_action_id;
  }
  if (stored->has_value()) {
    after = (*stored)->sequence;
    auto bytes = DecompressSnapshot((*stored)->bytes);
    if (!bytes.ok()) return bytes.status();
    std::string_view domain;
    if (absl::Status s = SplitSessionSnapshot(id_, *bytes, &perception_state, &domain); !s.ok()) {
      return s;
    }
    auto restored = os::SearchSession::Restore(domain_config_->workspace, domain_config_->options,
                                               seed, domain);
    if (!restored.ok()) return restored.status();
    search = *std::move(restored);
  } else {
    auto created =
        os::SearchSession::Create(domain_config_->workspace, domain_config_->options, seed);
    if (!created.ok()) return created.status();
    search = *std::move(created);
  }
  auto perception = MakePerception(*config_, *domain_config_, perception_setup_);
  if (!perception.ok()) return perception.status();
  if (!perception_state.empty()) {
    if (absl::Status s = (*perception)->RestoreState(perception_state); !s.ok()) {
      return absl::DataLossError(
          fmt::format("session {}: perception state: {}", id_, std::string(s.message())));
    }
  }
  bool perception_used = !perception_state.empty();

  // Re-execute the steps after the snapshot: the same observation, simulation count and
  // override give the same step (redo_record.h). The limits of the time they were accepted
  // no longer matter.
  auto steps = store_->LoadStepsAfter(id_, after);
  if (!steps.ok()) return steps.status();
  ObservationLimits any;
  any.base_tolerance = any.angle_tolerance = any.lift_tolerance =
      std::numeric_limits<double>::infinity();
  any.max_objects = std::numeric_limits<int>::max();
  perception::CloudLimits any_cloud;
  any_cloud.max_points = std::numeric_limits<std::size_t>::max();
  perception::ImageLimits any_image;
  any_image.max_width = any_image.max_height = std::numeric_limits<int>::max();
  std::deque<RedoLog::Entry> redo_log;
  for (const StoredStep& step : *steps) {
    if (step.redo.empty()) {
      return absl::DataLossError(fmt::format(
          "session {}: step {} has neither a snapshot nor a redo record", id_, step.sequence));
    }
    auto record = DecodeRedo(step.redo, step.frame);
    if (!record.ok()) {
      return absl::DataLossError(fmt::format("session {}: step {}: {}", id_, step.sequence,
                                             std::string(record.status().message())));
    }
    // A sensor frame goes through perception again, from the state the steps before left.
    const auto convert = [&]() -> absl::StatusOr<world::Measurement> {
      if (!record->observation.has_sensor_frame()) {
        return FromProto(record->observation, domain_config_->workspace, any);
      }
      auto frame = SensorFrameFromProto(record->observation, domain_config_->workspace, any,
                                        any_cloud, any_image);
      if (!frame.ok()) return frame.status();
      auto perceived =
          PerceiveFrame(**perception, *search, record->removed_object, *std::move(frame), id_);
      if (!perceived.ok()) return perceived.status();
      perception_used = true;
      return std::move(perceived->measurement);
    };
    const absl::StatusOr<world::Measurement> measurement = convert();
    if (!measurement.ok()) {
      return absl::DataLossError(fmt::format("session {}: step {}: {}", id_, step.sequence,
                                             std::string(measurement.status().message())));
    }
    auto result =
        search->Step(*measurement, planner::StopCondition::Simulations(record->simulations));
    if (!result.ok()) {
      return absl::DataLossError(fmt::format("session {}: step {} re-executed: {}", id_,
                                             step.sequence,
                                             std::string(result.status().message())));
    }
    // Applied as the step applied it: an override that had become impossible was dropped.
    const AppliedAction applied = ApplyOverride(record->override_action, result->action, *search);
    const os::ActionChoice& choice = applied.choice;
    if (incomplete != nullptr && step.action.empty()) {
      // Action ids count one per step up to the row's next one.
      RebuiltStep r;
      r.row = step;
      r.row.redo.clear();  // the stored record stays (SessionStore::CommitStep)
      r.row.observation = ObservationSummary(*measurement, *result, domain_config_->workspace);
      r.row.action = search->ActionName(choice);
      r.row.planning_seconds = result->plan.elapsed_seconds;
      r.reply =
          ToStepReply(id_, *search, step.sequence,
                      next_action_id - 1 - (steps->back().sequence - step.sequence), choice,
                      applied.overridden, *result, step.queue_seconds, 0.0, record->simulations);
      r.row.reply = r.reply.SerializeAsString();
      r.done = choice.done;
      if (choice.done) r.outcome = OutcomeOf(choice);
      incomplete->push_back(std::move(r));
    }
    // An empty action: the step was stored with its redo record only (the commitment) and
    // the server stopped before its complete row was written.
    if (const std::string name = search->ActionName(choice);
        !step.action.empty() && name != step.action) {
      // Determinism is the contract this rests on; a break is a bug to report, and the
      // re-executed session is still a valid belief to continue from.
      spdlog::error("session {}: step {} re-executed to '{}', the log says '{}'", id_,
                    step.sequence, name, step.action);
    }
    redo_log.emplace_back(step.sequence, (step.action.empty() ? result->plan.elapsed_seconds
                                                              : step.planning_seconds) +
                                             record->perception_seconds);
    const double spent =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (limit_seconds > 0.0 && spent > limit_seconds && step.sequence != steps->back().sequence) {
      return absl::DeadlineExceededError(fmt::format(
          "re-executing its steps took {:.1f} s by step {} of {}, beyond the restore limit of "
          "{} s",
          spent, step.sequence, steps->back().sequence, limit_seconds));
    }
  }
  domain_ = std::move(search);
  perception_ = *std::move(perception);
  perception_used_ = perception_used;
  redo_log_.Replace(std::move(redo_log));
  return absl::OkStatus();
}

std::optional<world::PageString> ServerSession::SnapshotBytes(
    const std::function<bool()>& yield) const {
  return EncodeSessionSnapshot(perception_used_ ? perception_.get() : nullptr, *domain_, yield);
}

absl::StatusOr<bool> ServerSession::Checkpoint(bool may_yield, StoreWriter* writes) {
  {
    // A snapshot must not cover a step whose complete row is still being written: a restore
    // would then neither re-execute the step nor find its reply.
    // The row follows its step by ~20 ms: worth waiting for on this background thread.
    absl::MutexLock lock(&mu_);
    const absl::Condition written(
        +[](int* pending) { return *pending == 0; }, &pending_writes_);
    if (!may_yield) {
      mu_.Await(written);
    } else if (!mu_.AwaitWithTimeout(written, absl::Milliseconds(200))) {
      return absl::AbortedError("a step's row is still being written");
    }
  }
  if (may_yield) {
    // A step under way (waiting for a worker, or planning) will schedule the checkpoint
    // again; taking it now costs store writes that step commits wait for, worth it only once
    // a restart would have much to re-execute.
    if (step_mu_.TryLock()) {
      step_mu_.Unlock();
    } else if (redo_log_.Below(0.25)) {
      return absl::AbortedError("a step is under way and little is left to redo");
    }
  }
  if (!may_yield) {
    LockDomain();
  } else {
    if (domain_waiters_.load() > 0)
      return absl::AbortedError("a step is planning or being committed");
    if (!domain_mu_.TryLock()) return absl::AbortedError("a step is planning or being committed");
  }
  std::uint64_t sequence = 0;
  absl::StatusOr<std::optional<world::PageString>> bytes =
      CheckpointBytesLocked(may_yield, &sequence);
  domain_mu_.Unlock();
  if (!bytes.ok()) return bytes.status();
  if (!bytes->has_value()) return false;
  // Stored without step_mu_, so that a step arriving meanwhile does not wait for the write:
  // the store keeps the newest snapshot whatever the order.
  const auto save = [&]() -> absl::Status {
    absl::Status s = store_->SaveSnapshot(id_, sequence, **bytes);
    if (s.ok() && closed()) {
      // Closed meanwhile: its snapshot is dropped after this one was written.
      (void)store_->DropSnapshot(id_);
    }
    return s;
  };
  if (absl::Status s = writes != nullptr ? writes->Post(save).get() : save(); !s.ok()) {
    return absl::Status(s.code(), fmt::format("session {}: {}", id_, std::string(s.message())));
  }
  redo_log_.DropThrough(sequence);
  return true;
}

absl::StatusOr<std::optional<world::PageString>> ServerSession::CheckpointBytesLocked(
    bool may_yield, std::uint64_t* sequence) {
  // Between a step's planning and its commit the session is ahead of the store.
  if (uncommitted_) return absl::AbortedError("a step is being committed");
  if (redo_log_.empty() || !domain_) return std::optional<world::PageString>();
  {
    absl::MutexLock lock(&mu_);
    *sequence = row_.next_sequence - 1;
  }
  std::function<bool()> yield;
  if (may_yield) yield = [this] { return domain_waiters_.load() > 0; };
  std::optional<world::PageString> bytes = SnapshotBytes(yield);
  if (!bytes) return absl::AbortedError("a step arrived");
  return bytes;
}

}  // namespace ferret::server
