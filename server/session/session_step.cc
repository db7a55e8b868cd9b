// ServerSession::Step as its phases: admit, perceive, plan, override, commit (step_commit.cc),
// publish.
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "absl/cleanup/cleanup.h"
#include "server/convert/sensor_frame_convert.h"
#include "server/session/server_session.h"
#include "server/work/malloc_tuning.h"

namespace ferret::server {

namespace os = planner::object_search;

absl::StatusOr<v1::StepReply> ServerSession::Step(std::uint64_t sequence,
                                                  const v1::Observation& observation,
                                                  const v1::PlanningBudget& budget,
                                                  const StepContext& ctx) {
  {
    // A resend of the step in flight: with the same budget it wants that search's answer, which
    // then runs to its end even though its client is gone (ServerOptions::
    // gone_client_grace_seconds); with another budget it ends that search at once.
    absl::MutexLock lock(&mu_);
    if (in_flight_ && in_flight_->sequence == sequence) {
      const bool same = in_flight_->seconds == budget.seconds() &&
                        in_flight_->simulations == budget.simulations();
      (same ? awaited_ : superseded_).store(true);
    }
  }
  absl::MutexLock step_lock(&step_mu_);
  StepInFlight step(*this);
  auto admitted = Admit(sequence, observation, step);
  if (!admitted.ok()) return admitted.status();
  if (admitted->has_value()) return **admitted;  // the last reply again
  {
    absl::MutexLock lock(&mu_);
    in_flight_ = InFlight{sequence, budget.seconds(), budget.simulations()};
    superseded_.store(false);
    awaited_.store(false);
  }
  const absl::Cleanup ended = [this] {
    absl::MutexLock lock(&mu_);
    in_flight_.reset();
  };
  if (absl::Status s = Perceive(observation, budget, ctx, step); !s.ok()) return s;
  if (absl::Status s = Plan(ctx, step); !s.ok()) return s;
  domain_mu_.AssertHeld();  // Plan returns holding it; ~StepInFlight releases it
  ApplyPendingOverride(step);
  return Commit(ctx, step);  // and publish
}

ServerSession::StepInFlight::~StepInFlight() {
  // The frame's write reads the request's observation, which ends with the call.
  if (frame_write.valid()) frame_write.wait();
  // Runs while domain_mu_ is held (when it is), as the step's own code did.
  if (!committed && perception_changed && !rolled_back) {
    // Cheaper than a copy of the fused map at every step: failures after perception are
    // internal errors, a deadline perception used up, a cancelled search.
    if (absl::Status s = session.RollBack(); !s.ok()) {
      spdlog::error("session {}: perception state not restored: {}", session.id_,
                    std::string(s.message()));
    }
  }
  if (holds_domain) {
    session.uncommitted_ = false;  // committed, or put back
    session.domain_mu_.Unlock();
  }
}

absl::StatusOr<std::optional<v1::StepReply>> ServerSession::Admit(
    std::uint64_t sequence, const v1::Observation& observation, StepInFlight& step) {
  absl::MutexLock lock(&mu_);
  if (row_.state == v1::SESSION_STATE_CLOSED) {
    return absl::FailedPreconditionError(fmt::format("session {} is closed", id_));
  }
  if (row_.state == v1::SESSION_STATE_FAILED) {
    return absl::FailedPreconditionError(
        fmt::format("session {} failed to restore: {}", id_, row_.failure));
  }
  if (last_reply_ && sequence + 1 == row_.next_sequence) {
    v1::StepReply replay = *last_reply_;
    replay.set_replayed(true);
    return std::optional<v1::StepReply>(std::move(replay));
  }
  if (sequence != row_.next_sequence) {
    return absl::AbortedError(fmt::format("sequence {} out of order: session {} expects {}",
                                          sequence, id_, row_.next_sequence));
  }
  if (row_.state == v1::SESSION_STATE_PAUSED) {
    return absl::FailedPreconditionError(
        fmt::format("session {} is paused by an operator; steps resume after ResumeSession", id_));
  }
  if (row_.state == v1::SESSION_STATE_DONE) {
    return absl::FailedPreconditionError(
        fmt::format("session {} is done after {} steps", id_, row_.steps));
  }
  const std::uint64_t echoed = observation.robot().last_action_id();
  if (echoed != 0 && echoed != last_action_.action_id()) {
    return absl::InvalidArgumentError(
        fmt::format("robot.last_action_id = {}, but the last action sent was {}", echoed,
                    last_action_.action_id()));
  }
  if (last_action_.has_remove_object() &&
      observation.robot().last_action_outcome() == v1::ACTION_OUTCOME_SUCCEEDED) {
    step.removed_object = last_action_.remove_object().object_id();
  }
  step.sequence = sequence;
  step.observation = &observation;
  step.row = row_;
  if (!row_.pending_override.empty()) step.pending_override.ParseFromString(row_.pending_override);
  return std::optional<v1::StepReply>();
}

// The domain lock (file comment of the header): a sensor step takes it before perception and
// keeps it; a measurement step takes it only in the planning job and after it, so that a
// background checkpoint can run while the step waits for a worker. The analysis cannot follow a
// lock taken on one branch only.
absl::Status ServerSession::Perceive(const v1::Observation& observation,
                                     const v1::PlanningBudget& budget, const StepContext& ctx,
                                     StepInFlight& step) ABSL_NO_THREAD_SAFETY_ANALYSIS {
  // Validate and convert before touching anything. A sensor frame then goes through
  // perception, whose changes are taken back unless the step is committed (~StepInFlight).
  auto converted = FromProto(budget, *domain_config_, ctx.input_limits);
  if (!converted.ok()) return converted.status();
  step.budget = *converted;
  step.sensor = observation.has_sensor_frame();
  const auto time_left = [&ctx]() -> absl::Status {
    if (!ctx.deadline) return absl::OkStatus();
    const double left =
        std::chrono::duration<double>(*ctx.deadline - std::chrono::system_clock::now()).count() -
        ctx.deadline_margin;
    if (left > 0.0) return absl::OkStatus();
    return absl::DeadlineExceededError(
        "the call's deadline leaves no time to plan; give the call at least the step's "
        "planning budget plus a margin");
  };
  if (step.sensor) {
    KeepFrameSizedBlocks();  // from now on this server's steps bring frames (malloc_tuning.h)
    // The frame's conversion (a depth image back-projected, images decoded) and its perception
    // run on a perception thread (perception_workers.h), this thread waiting.
    const auto on_perception_thread = [&](const std::function<void()>& job) -> absl::Status {
      if (ctx.perception == nullptr) {
        job();
        return absl::OkStatus();
      }
      double waited = 0.0;
      absl::Status ran = ctx.perception->Run(job, &waited);
      step.perception_queue_seconds += waited;
      return ran;
    };
    absl::StatusOr<SensorObservation> frame;
    if (absl::Status s = on_perception_thread([&] {
          frame = SensorFrameFromProto(observation, domain_config_->workspace,
                                       ctx.observation_limits, ctx.cloud_limits, ctx.image_limits);
        });
        !s.ok()) {
      return s;
    }
    if (!frame.ok()) return frame.status();
    if (absl::Status s = time_left(); !s.ok()) return s;
    // Stored while perception and the search run; the redo record refers to it. Not for a
    // step whose budget alone takes the redo log past its limit: it is snapshotted (Commit).
    if (MayRedo(ctx) && ctx.writer != nullptr &&
        redo_log_.Seconds() + step.budget.seconds <= ctx.redo_limit_seconds) {
      step.frame_write =
          PostFrame(step.sequence, observation,
                    ctx.frame_writer != nullptr ? *ctx.frame_writer : *ctx.writer, ctx.metrics);
    }
    LockDomain();
    step.holds_domain = true;
    uncommitted_ = true;
    // Taken here, under the domain lock this thread holds while the perception thread runs.
    perception::Pipeline& pipeline = *perception_;
    const os::SearchSession& domain = *domain_;
    absl::StatusOr<PerceivedFrame> perceived;
    absl::Status ran = on_perception_thread([&] {
      perceived = PerceiveFrame(pipeline, domain, step.removed_object, *std::move(frame), id_,
                                &step.perception_changed);
    });
    if (step.perception_changed) perception_used_ = true;
    if (!ran.ok()) return ran;
    if (!perceived.ok()) return perceived.status();
    if (ctx.metrics && ctx.perception != nullptr) {
      ctx.metrics->Record("perception_wait", step.perception_queue_seconds);
    }
    step.perception_seconds = perceived->seconds;
    if (ctx.metrics) ctx.metrics->Record("perception", step.perception_seconds);
    step.measurement = std::move(perceived->measurement);
  } else {
    step.measurement = FromProto(observation, domain_config_->workspace, ctx.observation_limits);
  }
  if (!step.measurement.ok()) return step.measurement.status();
  return time_left();
}

bool ServerSession::MayRedo(const StepContext& ctx) const {
  return ctx.redo_limit_seconds > 0.0 && domain_config_->options.pomcp.threads == 1;
}

// Returns with domain_mu_ held in every case (see Perceive for why the analysis is off).
absl::Status ServerSession::Plan(const StepContext& ctx,
                                 StepInFlight& step) ABSL_NO_THREAD_SAFETY_ANALYSIS {
  {
    absl::MutexLock lock(&mu_);
    planning_ = true;
  }
  std::atomic<bool> cancel{false};
  // The commitment (file comment): a step that may be re-executed from its redo record stores
  // that record while its search finishes.
  step.may_redo = MayRedo(ctx);
  const bool may_commit = step.may_redo && ctx.writer != nullptr && ctx.commit_lead_seconds > 0.0;
  // The search ends when the session is being closed, a resend with another budget came,
  // nobody can take the answer (ctx.cut), or its client is gone (ctx.client_gone) while nobody
  // resent the step and its count is not committed yet. The first of these seen is kept.
  enum Cause : int { kNotCancelled, kClosing, kSuperseded, kCut, kClientGone };
  std::atomic<int> cause{kNotCancelled};
  const std::function<bool()> cancelled = [&] {
    const int why =
        closing_.load()        ? kClosing
        : superseded_.load()   ? kSuperseded
        : ctx.cut && ctx.cut() ? kCut
        : !awaited_.load() && !step.intent_posted.load() && ctx.client_gone && ctx.client_gone()
            ? kClientGone
            : kNotCancelled;
    if (why == kNotCancelled) return false;
    int first = kNotCancelled;
    cause.compare_exchange_strong(first, why);
    return true;
  };
  const absl::Status ran = ctx.pool->Run(
      [&]() ABSL_NO_THREAD_SAFETY_ANALYSIS {
        // The stop condition starts when a worker does: queue wait does not eat the budget,
        // only the call's deadline.
        planner::StopCondition stop;
        if (step.budget.simulations > 0) stop.SetMaxSimulations(step.budget.simulations);
        double limit = step.budget.seconds > 0.0 ? step.budget.seconds
                                                 : std::numeric_limits<double>::infinity();
        if (ctx.deadline) {
          limit = std::min(
              limit, std::chrono::duration<double>(*ctx.deadline - std::chrono::system_clock::now())
                             .count() -
                         ctx.deadline_margin);
        }
        if (std::isfinite(limit)) stop.SetDeadline(std::max(0.0, limit));
        stop.SetCancelFlag(&cancel);
        const auto domain_start = std::chrono::steady_clock::now();
        if (may_commit) {
          const double lead = ctx.commit_lead != nullptr ? ctx.commit_lead->Seconds(limit)
                                                         : ctx.commit_lead_seconds;
          if (ctx.metrics) ctx.metrics->Record("commit_lead", lead);
          stop.SetCommitment(lead, [&](const planner::StopCondition::CommitPoint& point) {
            const double elapsed =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - domain_start)
                    .count();
            return CommitIntent(point, elapsed, ctx, step);
          });
        }
        // Locked and unlocked on this worker thread (a sensor step holds the lock already).
        if (!step.sensor) LockDomain();
        step.result = domain_->Step(*step.measurement, stop);
        step.domain_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - domain_start).count();
        if (step.result.ok()) uncommitted_ = true;
        if (!step.sensor) domain_mu_.Unlock();
      },
      cancelled, &cancel, &step.queue_seconds);
  if (!step.sensor) {
    LockDomain();
    step.holds_domain = true;
  }
  // The reply waits for the stored redo record; the search did not.
  if (step.intent) {
    const auto wait_start = std::chrono::steady_clock::now();
    step.intent_stored = step.intent->get();
    if (ctx.metrics) {
      ctx.metrics->Record(
          "store_commit",
          std::chrono::duration<double>(std::chrono::steady_clock::now() - wait_start).count(),
          !step.intent_stored->ok());
    }
  }
  if (!ran.ok() || !step.result.ok()) {
    {
      absl::MutexLock lock(&mu_);
      planning_ = false;
    }
    if (step.intent_stored && step.intent_stored->ok()) {
      // Cannot happen (a committed search runs to its count, and the domain step fails only
      // before searching); were it to, the store holds a step memory does not.
      spdlog::error("session {}: step {} stored but not completed: {}", id_, step.sequence,
                    std::string((ran.ok() ? step.result.status() : ran).message()));
    }
    return ran.ok() ? step.result.status() : ran;
  }
  if (step.intent_stored && !step.intent_stored->ok()) {
    return FailCommit(step, *step.intent_stored);
  }
  if (step.result->plan.termination == planner::Termination::kCancelled) {
    // Its answer is what a resend gets, or the step is withdrawn: worth a line either way.
    const int why = cause.load();
    const bool withdrawn = why == kClientGone && !step.intent;
    spdlog::info("session {}: step {} search cancelled after {} simulations ({}){}", id_,
                 step.sequence, step.result->plan.simulations,
                 why == kClosing      ? "the session is closing"
                 : why == kSuperseded ? "a resend changed its budget"
                 : why == kCut        ? "the drain ended its call, or another replica took it over"
                                      : "its client is gone",
                 withdrawn ? "; the step is not stored" : "");
    if (withdrawn) {
      // Stored, its short answer would be what the robot's resend gets, and the episode would
      // differ from one whose connection held: the resend plans it afresh instead.
      Withdraw(step);
      return absl::CancelledError(
          fmt::format("the client went away before the search of step {} ended; the step was "
                      "not stored, resend it",
                      step.sequence));
    }
  }
  if (ctx.metrics) {
    ctx.metrics->Record("planning", step.result->plan.elapsed_seconds);
    ctx.metrics->Record("queue_wait", step.queue_seconds);
    ctx.metrics->Record("belief_update", step.result->update_seconds);
    ctx.metrics->Record("domain_step", step.domain_seconds);
  }
  return absl::OkStatus();
}

void ServerSession::ApplyPendingOverride(StepInFlight& step) {
  step.applied = ApplyOverride(step.pending_override, step.result->action, *domain_);
  if (!step.applied.dropped.ok()) {
    spdlog::warn("session {}: override dropped: {}", id_,
                 std::string(step.applied.dropped.message()));
  }
}

void ServerSession::PublishLocked(const v1::StepReply& reply, std::size_t detected,
                                  const os::SessionStep& result) {
  last_reply_ = reply;
  last_action_ = reply.action();
  RefreshBeliefLocked();
  v1::SessionEvent event;
  event.set_kind(v1::SessionEvent::KIND_STEP);
  *event.mutable_session() = DescribeLocked();
  event.mutable_session()->clear_config();  // in the watch's first event (service.proto)
  *event.mutable_step() = reply;
  event.set_detected_objects(static_cast<std::uint32_t>(detected));
  event.set_best_target_probability(result.best_target_probability);
  events_.Publish(std::move(event));
}

}  // namespace ferret::server
