#include "server/session/server_session.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <string_view>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "absl/cleanup/cleanup.h"

#include "server/convert/action_convert.h"
#include "server/convert/belief_convert.h"
#include "server/convert/sensor_frame_convert.h"
#include "server/session/redo_record.h"
#include "server/store/snapshot_codec.h"

namespace ferret::server {
namespace {

namespace os = planner::object_search;
constexpr std::size_t kMaxEvents = 256;

v1::SessionOutcome OutcomeOf(const os::ActionChoice &choice) {
  return choice.kind == os::ObjectSearchModel::Kind::kDeclare ||
                 choice.kind == os::ObjectSearchModel::Kind::kDeclareGuess
             ? v1::SESSION_OUTCOME_DECLARED
             : v1::SESSION_OUTCOME_STEP_LIMIT;
}

double UnixNow() {
  return std::chrono::duration<double>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Summary(const world::Measurement &m, const os::SessionStep &st,
                    const world::Workspace &w) {
  return fmt::format(
      "base {}, head {}, lift {}; {} objects ({} new); best p = {:.3f}",
      w.base_poses[static_cast<std::size_t>(m.config.base)].name,
      w.head_presets[static_cast<std::size_t>(m.config.head)].name,
      w.lift_levels[static_cast<std::size_t>(m.config.lift)].name,
      m.objects.size(), st.new_objects, st.best_target_probability);
}

v1::PlanStats ToProto(const os::SessionStep &st, double queue_seconds,
                      double budget_seconds, std::uint64_t budget_simulations) {
  v1::PlanStats p;
  p.set_simulations_fresh(st.plan.simulations);
  p.set_simulations_replayed(st.replayed);
  p.set_simulations_inherited(st.inherited_visits);
  p.set_tree_nodes(st.plan.tree_nodes);
  p.set_max_depth(static_cast<std::uint32_t>(std::max(0, st.plan.max_depth)));
  p.set_planning_seconds(st.plan.elapsed_seconds);
  p.set_replay_seconds(st.replay_seconds);
  p.set_belief_update_seconds(st.update_seconds);
  p.set_queue_seconds(queue_seconds);
  double used = 0.0;
  if (budget_seconds > 0.0)
    used = std::max(used, st.plan.elapsed_seconds / budget_seconds);
  if (budget_simulations > 0) {
    used = std::max(used, static_cast<double>(st.plan.simulations) /
                              static_cast<double>(budget_simulations));
  }
  p.set_budget_used(std::clamp(used, 0.0, 1.0));
  p.set_particles(static_cast<std::uint32_t>(st.particles));
  p.set_expected_value(st.plan.expected_value);
  p.set_node_budget_reached(st.plan.node_budget_reached);
  p.set_termination(std::string(planner::ToString(st.plan.termination)));
  p.set_new_objects(static_cast<std::uint32_t>(st.new_objects));
  return p;
}

// A stored snapshot holds the domain session's bytes, preceded (for sessions
// that took sensor frames) by the perception state: kPerceptionTag, its length
// (u64, little-endian), its bytes.
constexpr std::string_view kPerceptionTag = "FPS1";

// Splits a decompressed snapshot into the perception state (empty when there is
// none) and the domain session's bytes.
absl::Status SplitSnapshot(const std::string &id, std::string_view bytes,
                           std::string *perception_state,
                           std::string_view *domain) {
  perception_state->clear();
  if (bytes.substr(0, kPerceptionTag.size()) == kPerceptionTag) {
    std::uint64_t n = 0;
    if (bytes.size() < kPerceptionTag.size() + sizeof(n)) {
      return absl::DataLossError(
          fmt::format("session {}: truncated perception state", id));
    }
    std::memcpy(&n, bytes.data() + kPerceptionTag.size(), sizeof(n));
    bytes.remove_prefix(kPerceptionTag.size() + sizeof(n));
    if (n > bytes.size()) {
      return absl::DataLossError(
          fmt::format("session {}: truncated perception state", id));
    }
    perception_state->assign(bytes.substr(0, n));
    bytes.remove_prefix(n);
  }
  *domain = bytes;
  return absl::OkStatus();
}

// The perception pipeline of a session: the target images of its config are the
// detector's templates. INVALID_ARGUMENT for an image that does not decode or
// has no texture to match.
absl::StatusOr<std::unique_ptr<perception::Pipeline>>
MakePerception(const v1::SessionConfig &config, const DomainConfig &d,
               const PerceptionSetup &setup) {
  std::vector<perception::Image> targets;
  for (int i = 0; i < config.target().images_size(); ++i) {
    auto image = perception::DecodeImage(config.target().images(i),
                                         perception::ImageEncoding::kPng, 0, 0);
    if (!image.ok()) {
      return absl::InvalidArgumentError(fmt::format(
          "target.images[{}]: {}", i, std::string(image.status().message())));
    }
    targets.push_back(*std::move(image));
  }
  perception::PipelineOptions options;
  if (!setup.semantic.model_path.empty() &&
      !config.target().class_name().empty()) {
    const auto &names = setup.semantic.class_names;
    if (std::find(names.begin(), names.end(), config.target().class_name()) ==
        names.end()) {
      return absl::InvalidArgumentError(fmt::format(
          "target.class_name '{}' is not a class of the server's semantic "
          "model ({} classes, "
          "e.g. '{}'); leave it empty to detect with the target images alone",
          config.target().class_name(), names.size(),
          names.empty() ? "" : names.front()));
    }
    options.semantic = setup.semantic;
    options.target_class = config.target().class_name();
  }
  auto pipeline = perception::Pipeline::Create(d.workspace, options, targets);
  if (!pipeline.ok()) {
    return absl::Status(pipeline.status().code(),
                        fmt::format("perception: {}",
                                    std::string(pipeline.status().message())));
  }
  return pipeline;
}

} // namespace

ServerSession::ServerSession(StoredSession row, v1::SessionConfig config,
                             DomainConfig domain, SessionStore *store,
                             PerceptionSetup setup)
    : id_(row.id), owner_(row.owner), request_id_(row.request_id),
      created_at_(row.created_at), config_(std::move(config)),
      domain_config_(std::move(domain)), store_(store),
      perception_setup_(std::move(setup)), row_(std::move(row)) {}

absl::StatusOr<std::unique_ptr<ServerSession>>
ServerSession::Create(StoredSession row, SessionStore *store,
                      const PerceptionSetup &setup) {
  v1::SessionConfig config;
  if (!config.ParseFromString(row.config))
    return absl::InternalError("unparsable config");
  auto domain = FromProto(config);
  if (!domain.ok())
    return domain.status();
  auto search =
      os::SearchSession::Create(domain->workspace, domain->options, row.seed);
  if (!search.ok())
    return search.status();
  auto perception = MakePerception(config, *domain, setup);
  if (!perception.ok())
    return perception.status();
  if (absl::Status s = store->CreateSession(row); !s.ok())
    return s;
  std::unique_ptr<ServerSession> session(new ServerSession(
      std::move(row), std::move(config), *std::move(domain), store, setup));
  session->domain_ = *std::move(search);
  session->perception_ = *std::move(perception);
  std::lock_guard lock(session->mu_);
  session->RefreshBeliefLocked();
  return session;
}

absl::StatusOr<std::unique_ptr<ServerSession>>
ServerSession::Restore(StoredSession row, SessionStore *store,
                       const PerceptionSetup &setup) {
  v1::SessionConfig config;
  if (!config.ParseFromString(row.config)) {
    return absl::DataLossError(
        fmt::format("session {}: unparsable config", row.id));
  }
  auto domain = FromProto(config);
  if (!domain.ok())
    return domain.status();
  if (row.state == v1::SESSION_STATE_PLANNING ||
      row.state == v1::SESSION_STATE_RESTORING) {
    row.state = v1::SESSION_STATE_WAITING;
  }
  std::unique_ptr<ServerSession> session(
      new ServerSession(row, config, *domain, store, setup));
  auto last = store->LoadLastStep(row.id);
  if (!last.ok())
    return last.status();
  // A last step without its reply was stored with its redo record only (the
  // commitment).
  const bool incomplete = last->has_value() && (*last)->action.empty();
  if (last->has_value() && !incomplete) {
    v1::StepReply reply;
    if (!reply.ParseFromString((*last)->reply)) {
      return absl::DataLossError(
          fmt::format("session {}: unparsable stored reply", row.id));
    }
    session->last_action_ = reply.action();
    session->last_reply_ = std::move(reply);
  }
  if (row.state != v1::SESSION_STATE_CLOSED) {
    std::vector<RebuiltStep> rebuilt;
    if (absl::Status s = session->LoadFromStore(&rebuilt); !s.ok())
      return s;
    if (static_cast<std::uint32_t>(session->domain_->steps()) != row.steps) {
      return absl::DataLossError(
          fmt::format("session {}: the store holds {} steps, its row says {}",
                      row.id, session->domain_->steps(), row.steps));
    }
    if (incomplete &&
        (rebuilt.empty() || rebuilt.back().row.sequence != (*last)->sequence)) {
      // Its complete row failed to be written and a snapshot covers it
      // (checkpoints wait for the rows being written): the belief is whole,
      // only a resend of that step cannot be answered again.
      spdlog::warn(
          "session {}: step {} has no stored reply; a resend of it is refused",
          row.id, (*last)->sequence);
    }
    session->CompleteRebuiltSteps(rebuilt);
  }
  std::lock_guard lock(session->mu_);
  session->RefreshBeliefLocked();
  return session;
}

void ServerSession::CompleteRebuiltSteps(
    const std::vector<RebuiltStep> &rebuilt) {
  if (rebuilt.empty())
    return;
  std::lock_guard row_lock(row_write_mu_);
  std::lock_guard lock(mu_);
  const RebuiltStep &newest = rebuilt.back();
  if (newest.row.sequence + 1 == row_.next_sequence) {
    last_reply_ = newest.reply;
    last_action_ = newest.reply.action();
    if (newest.done) {
      row_.state = v1::SESSION_STATE_DONE;
      row_.outcome = newest.outcome;
    }
  }
  for (const RebuiltStep &step : rebuilt) {
    if (absl::Status s = store_->CommitStep(row_, step.row, std::nullopt);
        !s.ok()) {
      spdlog::warn("session {}: step {} row not completed: {}", id_,
                   step.row.sequence, std::string(s.message()));
      continue;
    }
    spdlog::info("session {}: step {} completed from its redo record ({})", id_,
                 step.row.sequence, step.row.action);
  }
}

void ServerSession::RefreshBeliefLocked() {
  if (!domain_)
    return;
  belief_ = ToProto(*domain_);
  belief_.set_session_id(id_);
  belief_.set_sequence(row_.next_sequence - 1);
}

v1::Session ServerSession::DescribeLocked() const {
  v1::Session s;
  s.set_id(id_);
  *s.mutable_config() = config_;
  s.set_state(planning_ ? v1::SESSION_STATE_PLANNING
                        : static_cast<v1::SessionState>(row_.state));
  s.set_outcome(static_cast<v1::SessionOutcome>(row_.outcome));
  s.set_seed(row_.seed);
  s.set_next_sequence(row_.next_sequence);
  s.set_steps(row_.steps);
  s.set_objects(static_cast<std::uint32_t>(belief_.objects_size()));
  s.set_created_at(row_.created_at);
  s.set_updated_at(row_.updated_at);
  s.set_owner(owner_);
  if (last_action_.kind_case() != v1::Action::KIND_NOT_SET)
    *s.mutable_last_action() = last_action_;
  return s;
}

v1::Session ServerSession::Describe() const {
  std::lock_guard lock(mu_);
  return DescribeLocked();
}

bool ServerSession::closed() const {
  std::lock_guard lock(mu_);
  return row_.state == v1::SESSION_STATE_CLOSED;
}

std::uint64_t ServerSession::next_sequence() const {
  std::lock_guard lock(mu_);
  return row_.next_sequence;
}

void ServerSession::PublishLocked(v1::SessionEvent event) {
  events_.push_back(std::move(event));
  ++last_event_;
  if (events_.size() > kMaxEvents)
    events_.pop_front();
  events_cv_.notify_all();
}

std::uint64_t
ServerSession::WaitEvents(std::uint64_t after,
                          std::chrono::milliseconds timeout,
                          std::vector<v1::SessionEvent> *out) const {
  std::unique_lock lock(mu_);
  events_cv_.wait_for(lock, timeout, [&] { return last_event_ > after; });
  const std::uint64_t first = last_event_ - events_.size() + 1;
  if (out == nullptr)
    return last_event_;
  for (std::uint64_t n = std::max(after + 1, first); n <= last_event_; ++n) {
    out->push_back(events_[n - first]);
  }
  return last_event_;
}

void ServerSession::WakeWatchers() const { events_cv_.notify_all(); }

v1::SessionEvent ServerSession::SnapshotEvent() const {
  std::lock_guard lock(mu_);
  v1::SessionEvent e;
  e.set_kind(v1::SessionEvent::KIND_SNAPSHOT);
  *e.mutable_session() = DescribeLocked();
  if (last_reply_)
    *e.mutable_step() = *last_reply_;
  double best = 0.0;
  for (const auto &o : belief_.objects())
    best = std::max(best, o.target_probability());
  e.set_best_target_probability(best);
  return e;
}

absl::Status ServerSession::RollBack() { return LoadFromStore(); }

void ServerSession::LockDomain(std::unique_lock<std::mutex> &lock) {
  domain_waiters_.fetch_add(1);
  lock.lock();
  domain_waiters_.fetch_sub(1);
}

absl::Status
ServerSession::LoadFromStore(std::vector<RebuiltStep> *incomplete) {
  auto stored = store_->LoadSnapshot(id_);
  if (!stored.ok())
    return stored.status();
  std::uint64_t after = 0;
  std::string perception_state;
  std::unique_ptr<os::SearchSession> search;
  if (stored->has_value()) {
    after = (*stored)->sequence;
    auto bytes = DecompressSnapshot((*stored)->bytes);
    if (!bytes.ok())
      return bytes.status();
    std::string_view domain;
    if (absl::Status s = SplitSnapshot(id_, *bytes, &perception_state, &domain);
        !s.ok())
      return s;
    auto restored = os::SearchSession::Restore(
        domain_config_.workspace, domain_config_.options, row_.seed, domain);
    if (!restored.ok())
      return restored.status();
    search = *std::move(restored);
  } else {
    auto created = os::SearchSession::Create(domain_config_.workspace,
                                             domain_config_.options, row_.seed);
    if (!created.ok())
      return created.status();
    search = *std::move(created);
  }
  auto perception = MakePerception(config_, domain_config_, perception_setup_);
  if (!perception.ok())
    return perception.status();
  if (!perception_state.empty()) {
    if (absl::Status s = (*perception)->RestoreState(perception_state);
        !s.ok()) {
      return absl::DataLossError(fmt::format("session {}: perception state: {}",
                                             id_, std::string(s.message())));
    }
  }
  perception_used_ = !perception_state.empty();

  // Re-execute the steps after the snapshot: the same observation, simulation
  // count and override give the same step (redo_record.h). The limits of the
  // time they were accepted no longer matter.
  auto steps = store_->LoadStepsAfter(id_, after);
  if (!steps.ok())
    return steps.status();
  ObservationLimits any;
  any.base_tolerance = any.angle_tolerance = any.lift_tolerance =
      std::numeric_limits<double>::infinity();
  any.max_objects = std::numeric_limits<int>::max();
  std::deque<std::pair<std::uint64_t, double>> redo_log;
  for (const StoredStep &step : *steps) {
    if (step.redo.empty()) {
      return absl::DataLossError(fmt::format(
          "session {}: step {} has neither a snapshot nor a redo record", id_,
          step.sequence));
    }
    auto record = DecodeRedo(step.redo);
    if (!record.ok()) {
      return absl::DataLossError(
          fmt::format("session {}: step {}: {}", id_, step.sequence,
                      std::string(record.status().message())));
    }
    auto measurement =
        FromProto(record->observation, domain_config_.workspace, any);
    if (!measurement.ok()) {
      return absl::DataLossError(
          fmt::format("session {}: step {}: {}", id_, step.sequence,
                      std::string(measurement.status().message())));
    }
    auto result = search->Step(
        *measurement, planner::StopCondition::Simulations(record->simulations));
    if (!result.ok()) {
      return absl::DataLossError(
          fmt::format("session {}: step {} re-executed: {}", id_, step.sequence,
                      std::string(result.status().message())));
    }
    os::ActionChoice choice = result->action;
    bool overridden = false;
    if (record->override_action.kind_case() != v1::Action::KIND_NOT_SET) {
      // Applied as the step applied it: an override that had become impossible
      // was dropped.
      auto target = OverrideFromProto(record->override_action, *search);
      auto applied =
          target.ok()
              ? search->OverrideLastAction(target->first, target->second)
              : absl::StatusOr<os::ActionChoice>(target.status());
      if (applied.ok()) {
        choice = *applied;
        overridden = true;
      }
    }
    if (incomplete != nullptr && step.action.empty()) {
      // Action ids count one per step up to the row's next one.
      RebuiltStep r;
      r.row = step;
      r.row.observation =
          Summary(*measurement, *result, domain_config_.workspace);
      r.row.action = search->ActionName(choice);
      r.row.planning_seconds = result->plan.elapsed_seconds;
      r.reply = ReplyFor(*search, step.sequence,
                         row_.next_action_id - 1 -
                             (steps->back().sequence - step.sequence),
                         choice, overridden, *result, step.queue_seconds, 0.0,
                         record->simulations);
      r.row.reply = r.reply.SerializeAsString();
      r.done = choice.done;
      if (choice.done)
        r.outcome = OutcomeOf(choice);
      incomplete->push_back(std::move(r));
    }
    // An empty action: the step was stored with its redo record only (the
    // commitment) and the server stopped before its complete row was written.
    if (const std::string name = search->ActionName(choice);
        !step.action.empty() && name != step.action) {
      // Determinism is the contract this rests on; a break is a bug to report,
      // and the re-executed session is still a valid belief to continue from.
      spdlog::error(
          "session {}: step {} re-executed to '{}', the log says '{}'", id_,
          step.sequence, name, step.action);
    }
    redo_log.emplace_back(step.sequence, step.action.empty()
                                             ? result->plan.elapsed_seconds
                                             : step.planning_seconds);
  }
  domain_ = std::move(search);
  perception_ = *std::move(perception);
  std::lock_guard lock(redo_mu_);
  redo_log_ = std::move(redo_log);
  return absl::OkStatus();
}

std::optional<std::string>
ServerSession::SnapshotBytes(const std::function<bool()> &yield) const {
  SnapshotCompressor compressor;
  bool yielded = false;
  // Large pieces are compressed 256 KiB at a time (under a millisecond each),
  // so that a step that arrives waits little for a yielding checkpoint.
  constexpr std::size_t kSlice = 256 << 10;
  auto add = [&](std::string_view piece) {
    while (!piece.empty() && !yielded) {
      if (yield && yield()) {
        yielded = true;
        return;
      }
      const std::string_view slice = piece.substr(0, kSlice);
      compressor.Add(slice);
      piece.remove_prefix(slice.size());
    }
  };
  if (perception_used_) {
    const std::string state = perception_->SaveState();
    const std::uint64_t n = state.size();
    add(kPerceptionTag);
    add(std::string_view(reinterpret_cast<const char *>(&n), sizeof(n)));
    add(state);
  }
  domain_->Snapshot(add);
  if (yielded)
    return std::nullopt;
  return compressor.Finish();
}

absl::StatusOr<bool> ServerSession::Checkpoint(bool may_yield) {
  {
    // A snapshot must not cover a step whose complete row is still being
    // written: a restore would then neither re-execute the step nor find its
    // reply. The row follows its step by ~20 ms: worth waiting for on this
    // background thread.
    std::unique_lock lock(mu_);
    const auto written = [this] { return pending_writes_ == 0; };
    if (!may_yield) {
      writes_cv_.wait(lock, written);
    } else if (!writes_cv_.wait_for(lock, std::chrono::milliseconds(200),
                                    written)) {
      return absl::AbortedError("a step's row is still being written");
    }
  }
  if (may_yield) {
    // A step under way (waiting for a worker, or planning) will schedule the
    // checkpoint again; taking it now costs store writes that step commits wait
    // for, worth it only once a restart would have much to re-execute.
    std::unique_lock<std::mutex> probe(step_mu_, std::try_to_lock);
    if (!probe.owns_lock()) {
      std::lock_guard lock(redo_mu_);
      double backlog = 0.0;
      for (const auto &[sequence, seconds] : redo_log_)
        backlog += seconds;
      if (backlog < 0.25 * redo_limit_seconds_) {
        return absl::AbortedError(
            "a step is under way and little is left to redo");
      }
    }
  }
  std::uint64_t sequence = 0;
  std::optional<std::string> bytes;
  {
    std::unique_lock<std::mutex> domain_lock(domain_mu_, std::defer_lock);
    if (!may_yield) {
      LockDomain(domain_lock);
    } else if (domain_waiters_.load() > 0 || !domain_lock.try_lock()) {
      return absl::AbortedError("a step is planning or being committed");
    }
    // Between a step's planning and its commit the session is ahead of the
    // store.
    if (uncommitted_)
      return absl::AbortedError("a step is being committed");
    {
      std::lock_guard lock(redo_mu_);
      if (redo_log_.empty() || !domain_)
        return false;
    }
    {
      std::lock_guard lock(mu_);
      sequence = row_.next_sequence - 1;
    }
    std::function<bool()> yield;
    if (may_yield)
      yield = [this] { return domain_waiters_.load() > 0; };
    bytes = SnapshotBytes(yield);
    if (!bytes)
      return absl::AbortedError("a step arrived");
  }
  // Stored without step_mu_, so that a step arriving meanwhile does not wait
  // for the write: the store keeps the newest snapshot whatever the order.
  if (absl::Status s = store_->SaveSnapshot(id_, sequence, *bytes); !s.ok()) {
    return absl::Status(
        s.code(), fmt::format("session {}: {}", id_, std::string(s.message())));
  }
  if (closed()) {
    // Closed meanwhile: its snapshot is dropped after this one was written.
    (void)store_->DropSnapshot(id_);
  }
  std::lock_guard lock(redo_mu_);
  while (!redo_log_.empty() && redo_log_.front().first <= sequence)
    redo_log_.pop_front();
  return true;
}

double ServerSession::RedoSeconds() const {
  std::lock_guard lock(redo_mu_);
  double total = 0.0;
  for (const auto &[sequence, seconds] : redo_log_)
    total += seconds;
  return total;
}

v1::StepReply
ServerSession::ReplyFor(const os::SearchSession &domain, std::uint64_t sequence,
                        std::uint64_t action_id, const os::ActionChoice &choice,
                        bool overridden, const os::SessionStep &result,
                        double queue_seconds, double budget_seconds,
                        std::uint64_t budget_simulations) const {
  v1::StepReply reply;
  reply.set_session_id(id_);
  reply.set_sequence(sequence);
  *reply.mutable_action() = ToProto(choice, domain, action_id);
  reply.mutable_action()->set_overridden(overridden);
  *reply.mutable_stats() =
      ToProto(result, queue_seconds, budget_seconds, budget_simulations);
  v1::BeliefSummary *summary = reply.mutable_belief();
  summary->set_objects(static_cast<std::uint32_t>(domain.objects().size()));
  const std::vector<double> p = domain.TargetProbabilities();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] > summary->best_target_probability()) {
      summary->set_best_target_probability(p[i]);
      summary->set_best_object_id(domain.objects()[i].id);
    }
  }
  return reply;
}

void ServerSession::FinishStepLocked(const v1::StepReply &reply,
                                     std::size_t detected,
                                     const os::SessionStep &result) {
  last_reply_ = reply;
  last_action_ = reply.action();
  RefreshBeliefLocked();
  v1::SessionEvent event;
  event.set_kind(v1::SessionEvent::KIND_STEP);
  *event.mutable_session() = DescribeLocked();
  *event.mutable_step() = reply;
  event.set_detected_objects(static_cast<std::uint32_t>(detected));
  event.set_best_target_probability(result.best_target_probability);
  PublishLocked(std::move(event));
}

std::future<absl::Status>
ServerSession::PostIntent(std::uint64_t sequence, std::string redo,
                          double queue_seconds, StoreWriter &writer,
                          LatencyRecorder *metrics, CommitLead *lead) {
  StoredStep step;
  step.sequence = sequence;
  step.completed_at = UnixNow();
  step.reward = domain_config_.options.model.reward_step;
  step.queue_seconds = queue_seconds;
  step.redo = std::move(redo);
  return PostStepWrite(std::move(step), true, writer, metrics, lead);
}

void ServerSession::PostCompletion(StoredStep step, StoreWriter &writer,
                                   LatencyRecorder *metrics) {
  // Not waited for: the redo record stored before the reply is what a restore
  // needs; a lost completion is rebuilt by the restore (Restore).
  (void)PostStepWrite(std::move(step), false, writer, metrics);
}

std::future<absl::Status> ServerSession::PostStepWrite(StoredStep step,
                                                       bool counts_step,
                                                       StoreWriter &writer,
                                                       LatencyRecorder *metrics,
                                                       CommitLead *lead) {
  {
    std::lock_guard lock(mu_);
    ++pending_writes_;
  }
  const auto posted = std::chrono::steady_clock::now();
  return writer.Post([this, step = std::move(step), counts_step, metrics, lead,
                      posted]() -> absl::Status {
    const auto start = std::chrono::steady_clock::now();
    absl::Status stored;
    {
      std::lock_guard row_lock(row_write_mu_);
      StoredSession row;
      {
        std::lock_guard lock(mu_);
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
        std::lock_guard lock(mu_);
        row_ = row;
      }
    }
    if (!stored.ok() && !counts_step) {
      spdlog::warn(
          "session {}: step {} row not completed (a restore completes it): {}",
          id_, step.sequence, std::string(stored.message()));
    }
    if (metrics != nullptr) {
      metrics->Record(counts_step ? "redo_intent" : "step_completion",
                      std::chrono::duration<double>(
                          std::chrono::steady_clock::now() - start)
                          .count(),
                      !stored.ok());
    }
    if (lead != nullptr && stored.ok()) {
      lead->Record(std::chrono::duration<double>(
                       std::chrono::steady_clock::now() - posted)
                       .count());
    }
    WriteDone();
    return stored;
  });
}

void ServerSession::WriteDone() {
  std::lock_guard lock(mu_);
  --pending_writes_;
  writes_cv_.notify_all();
}

ServerSession::~ServerSession() {
  std::unique_lock lock(mu_);
  writes_cv_.wait(lock, [this] { return pending_writes_ == 0; });
}

absl::StatusOr<v1::StepReply>
ServerSession::Step(std::uint64_t sequence, const v1::Observation &observation,
                    const v1::PlanningBudget &budget, const StepContext &ctx) {
  std::lock_guard step_lock(step_mu_);
  StoredSession row;
  v1::Action pending_override;
  {
    std::lock_guard lock(mu_);
    if (row_.state == v1::SESSION_STATE_CLOSED) {
      return absl::FailedPreconditionError(
          fmt::format("session {} is closed", id_));
    }
    if (last_reply_ && sequence + 1 == row_.next_sequence) {
      v1::StepReply replay = *last_reply_;
      replay.set_replayed(true);
      return replay;
    }
    if (sequence != row_.next_sequence) {
      return absl::AbortedError(
          fmt::format("sequence {} out of order: session {} expects {}",
                      sequence, id_, row_.next_sequence));
    }
    if (row_.state == v1::SESSION_STATE_PAUSED) {
      return absl::FailedPreconditionError(
          fmt::format("session {} is paused by an operator; steps resume after "
                      "ResumeSession",
                      id_));
    }
    if (row_.state == v1::SESSION_STATE_DONE) {
      return absl::FailedPreconditionError(
          fmt::format("session {} is done after {} steps", id_, row_.steps));
    }
    const std::uint64_t echoed = observation.robot().last_action_id();
    if (echoed != 0 && echoed != last_action_.action_id()) {
      return absl::InvalidArgumentError(fmt::format(
          "robot.last_action_id = {}, but the last action sent was {}", echoed,
          last_action_.action_id()));
    }
    row = row_;
    if (!row_.pending_override.empty())
      pending_override.ParseFromString(row_.pending_override);
  }

  // The domain lock (file comment of the header): a sensor step takes it before
  // perception, a measurement step in the planning job and after it, so that a
  // background checkpoint can run while the step waits for a worker. The
  // cleanups below run while it is held.
  const bool sensor = observation.has_sensor_frame();
  std::unique_lock<std::mutex> domain_lock(domain_mu_, std::defer_lock);
  const absl::Cleanup settle = [&] {
    if (domain_lock.owns_lock())
      uncommitted_ = false; // committed, or put back
  };

  // Validate and convert before touching anything. A sensor frame then goes
  // through perception, whose state is put back unless the step is committed.
  absl::StatusOr<world::Measurement> measurement =
      absl::InternalError("no observation converted");
  std::string perception_before;
  double perception_seconds = 0.0;
  bool committed = false;
  const absl::Cleanup restore_perception = [&] {
    if (committed || perception_before.empty())
      return;
    if (absl::Status s = perception_->RestoreState(perception_before);
        !s.ok()) {
      spdlog::error("session {}: perception state not restored: {}", id_,
                    std::string(s.message()));
    }
  };
  if (sensor) {
    auto frame = SensorFrameFromProto(observation, domain_config_.workspace,
                                      ctx.observation_limits, ctx.cloud_limits,
                                      ctx.image_limits);
    if (!frame.ok())
      return frame.status();
    LockDomain(domain_lock);
    uncommitted_ = true;
    perception_before = perception_->SaveState();
    perception_used_ = true;
    auto perceived = perception_->Process(frame->frame);
    if (!perceived.ok())
      return perceived.status();
    frame->measurement.objects = perceived->Measurements();
    perception_seconds = perceived->timings.total_ms / 1000.0;
    if (ctx.metrics)
      ctx.metrics->Record("perception", perception_seconds);
    measurement = std::move(frame->measurement);
  } else {
    measurement = FromProto(observation, domain_config_.workspace,
                            ctx.observation_limits);
  }
  if (!measurement.ok())
    return measurement.status();
  double seconds = budget.seconds();
  std::uint64_t simulations = budget.simulations();
  if (!std::isfinite(seconds) || seconds < 0.0 || seconds > 600.0) {
    return absl::InvalidArgumentError(
        fmt::format("budget.seconds = {}, must be in [0, 600]", seconds));
  }
  if (simulations > 100'000'000) {
    return absl::InvalidArgumentError(fmt::format(
        "budget.simulations = {}, at most 100,000,000", simulations));
  }
  if (seconds == 0.0 && simulations == 0) {
    seconds = domain_config_.default_budget_seconds;
    simulations = domain_config_.default_budget_simulations;
  }
  if (ctx.deadline) {
    const double left = std::chrono::duration<double>(
                            *ctx.deadline - std::chrono::system_clock::now())
                            .count() -
                        ctx.deadline_margin;
    if (left <= 0.0) {
      return absl::DeadlineExceededError(
          "the call's deadline leaves no time to plan; give the call at least "
          "the step's "
          "planning budget plus a margin");
    }
  }

  {
    std::lock_guard lock(mu_);
    planning_ = true;
  }
  std::atomic<bool> cancel{false};
  absl::StatusOr<os::SessionStep> result =
      absl::InternalError("planning did not run");
  double queue_seconds = 0.0;
  double domain_seconds = 0.0;
  // The commitment (file comment): a measurement step that may be re-executed
  // from its redo record stores that record while its search finishes.
  const bool may_redo = ctx.redo_limit_seconds > 0.0 && !sensor &&
                        domain_config_.options.pomcp.threads == 1;
  const bool may_commit =
      may_redo && ctx.writer != nullptr && ctx.commit_lead_seconds > 0.0;
  std::optional<std::future<absl::Status>> intent;
  std::string intent_redo;
  const absl::Status ran = ctx.pool->Run(
      [&] {
        // The stop condition starts when a worker does: queue wait does not eat
        // the budget, only the call's deadline.
        planner::StopCondition stop;
        if (simulations > 0)
          stop.SetMaxSimulations(simulations);
        double limit =
            seconds > 0.0 ? seconds : std::numeric_limits<double>::infinity();
        if (ctx.deadline) {
          limit = std::min(limit,
                           std::chrono::duration<double>(
                               *ctx.deadline - std::chrono::system_clock::now())
                                   .count() -
                               ctx.deadline_margin);
        }
        if (std::isfinite(limit))
          stop.SetDeadline(std::max(0.0, limit));
        stop.SetCancelFlag(&cancel);
        const auto domain_start = std::chrono::steady_clock::now();
        if (may_commit) {
          const double lead = ctx.commit_lead != nullptr
                                  ? ctx.commit_lead->Seconds(limit)
                                  : ctx.commit_lead_seconds;
          if (ctx.metrics)
            ctx.metrics->Record("commit_lead", lead);
          stop.SetCommitment(
              lead,
              [&](const planner::StopCondition::CommitPoint &point)
                  -> std::optional<std::uint64_t> {
                const double elapsed =
                    std::chrono::duration<double>(
                        std::chrono::steady_clock::now() - domain_start)
                        .count();
                const double left = point.seconds_left;
                std::uint64_t total = point.max_simulations;
                if (std::isfinite(left)) {
                  // What the search will still run at its recent rate (its
                  // whole run's, belief update included, without one), with a
                  // margin: searches slow down as their trees grow, and a count
                  // run past the deadline delays the reply.
                  const double rate =
                      point.recent_rate > 0.0
                          ? point.recent_rate
                          : static_cast<double>(point.simulations) / elapsed;
                  if (point.simulations < 16 || !(rate > 0.0))
                    return std::nullopt;
                  total = std::min(
                      total, point.simulations +
                                 static_cast<std::uint64_t>(rate * left * 0.8));
                } else if (total == planner::StopCondition::kUnlimited) {
                  return std::nullopt;
                }
                const double planned =
                    std::isfinite(left) ? elapsed + left : 0.0;
                if (RedoSeconds() + planned > ctx.redo_limit_seconds)
                  return std::nullopt;
                RedoRecord redo;
                redo.simulations = total;
                redo.observation = observation;
                redo.override_action = pending_override;
                intent_redo = EncodeRedo(redo);
                intent = PostIntent(sequence, intent_redo, queue_seconds,
                                    *ctx.writer, ctx.metrics, ctx.commit_lead);
                return total;
              });
        }
        // Locked and unlocked on this worker thread (a sensor step holds the
        // lock already).
        std::unique_lock<std::mutex> job_lock(domain_mu_, std::defer_lock);
        if (!sensor)
          LockDomain(job_lock);
        result = domain_->Step(*measurement, stop);
        domain_seconds = std::chrono::duration<double>(
                             std::chrono::steady_clock::now() - domain_start)
                             .count();
        if (result.ok())
          uncommitted_ = true;
      },
      ctx.cancelled, &cancel, &queue_seconds);
  if (!sensor)
    LockDomain(domain_lock);
  auto stop_planning = [&] {
    std::lock_guard lock(mu_);
    planning_ = false;
  };
  // The reply waits for the stored redo record; the search did not.
  std::optional<absl::Status> intent_stored;
  if (intent) {
    const auto wait_start = std::chrono::steady_clock::now();
    intent_stored = intent->get();
    if (ctx.metrics) {
      ctx.metrics->Record("store_commit",
                          std::chrono::duration<double>(
                              std::chrono::steady_clock::now() - wait_start)
                              .count(),
                          !intent_stored->ok());
    }
  }
  if (!ran.ok() || !result.ok()) {
    stop_planning();
    if (intent_stored && intent_stored->ok()) {
      // Cannot happen (a committed search runs to its count, and the domain
      // step fails only before searching); were it to, the store holds a step
      // memory does not.
      spdlog::error("session {}: step {} stored but not completed: {}", id_,
                    sequence,
                    std::string((ran.ok() ? result.status() : ran).message()));
    }
    return ran.ok() ? result.status() : ran;
  }
  if (intent_stored && !intent_stored->ok()) {
    spdlog::error("session {}: step {} not committed: {}", id_, sequence,
                  std::string(intent_stored->message()));
    absl::Status back = RollBack();
    stop_planning();
    if (!back.ok()) {
      spdlog::error("session {}: rollback failed: {}", id_,
                    std::string(back.message()));
    }
    return absl::UnavailableError(fmt::format(
        "the step could not be stored ({}); nothing changed, resend it",
        std::string(intent_stored->message())));
  }
  if (ctx.metrics) {
    ctx.metrics->Record("planning", result->plan.elapsed_seconds);
    ctx.metrics->Record("queue_wait", queue_seconds);
    ctx.metrics->Record("belief_update", result->update_seconds);
    ctx.metrics->Record("domain_step", domain_seconds);
  }

  os::ActionChoice choice = result->action;
  bool overridden = false;
  if (pending_override.kind_case() != v1::Action::KIND_NOT_SET) {
    auto target = OverrideFromProto(pending_override, *domain_);
    absl::StatusOr<os::ActionChoice> applied =
        target.ok() ? domain_->OverrideLastAction(target->first, target->second)
                    : absl::StatusOr<os::ActionChoice>(target.status());
    if (applied.ok()) {
      choice = *applied;
      overridden = true;
    } else {
      spdlog::warn("session {}: override dropped: {}", id_,
                   std::string(applied.status().message()));
    }
  }

  // The stored row already counts a step stored with its redo record; otherwise
  // this one does.
  const std::uint64_t action_id = row.next_action_id;
  if (!intent_stored) {
    row.next_sequence = sequence + 1;
    row.next_action_id += 1;
    row.steps = static_cast<std::uint32_t>(domain_->steps());
    row.pending_override.clear();
  }
  v1::StepReply reply =
      ReplyFor(*domain_, sequence, action_id, choice, overridden, *result,
               queue_seconds, seconds, simulations);
  reply.mutable_stats()->set_perception_seconds(perception_seconds);
  StoredStep step;
  step.sequence = sequence;
  step.completed_at = UnixNow();
  step.observation = Summary(*measurement, *result, domain_config_.workspace);
  step.action = domain_->ActionName(choice);
  step.reward = domain_config_.options.model.reward_step;
  step.planning_seconds = result->plan.elapsed_seconds;
  step.queue_seconds = queue_seconds;
  step.reply = reply.SerializeAsString();

  if (intent_stored) {
    // Stored already; the complete row follows the reply, off its path.
    step.redo = intent_redo;
    committed = true;
    {
      std::lock_guard redo_lock(redo_mu_);
      redo_limit_seconds_ = ctx.redo_limit_seconds;
      redo_log_.emplace_back(sequence, step.planning_seconds);
    }
    {
      std::lock_guard lock(mu_);
      planning_ = false;
      row_.updated_at = step.completed_at;
      if (choice.done) {
        row_.state = v1::SESSION_STATE_DONE;
        row_.outcome = OutcomeOf(choice);
      }
      FinishStepLocked(reply, measurement->objects.size(), *result);
    }
    PostCompletion(std::move(step),
                   ctx.log_writer != nullptr ? *ctx.log_writer : *ctx.writer,
                   ctx.metrics);
    return reply;
  }

  if (choice.done) {
    row.state = v1::SESSION_STATE_DONE;
    row.outcome = OutcomeOf(choice);
  }
  row.updated_at = step.completed_at;
  // Deferred snapshot when re-executing the step is exact and cheap enough
  // (file comment).
  const bool deferred = may_redo && RedoSeconds() + step.planning_seconds <=
                                        ctx.redo_limit_seconds;
  const auto snapshot_start = std::chrono::steady_clock::now();
  std::optional<std::string> snapshot;
  if (deferred) {
    RedoRecord redo;
    redo.simulations = result->plan.simulations;
    redo.observation = observation;
    if (overridden)
      redo.override_action = pending_override;
    step.redo = EncodeRedo(redo);
  } else {
    snapshot = SnapshotBytes(nullptr);
  }
  std::lock_guard row_lock(row_write_mu_);
  {
    // An operator may have paused meanwhile: keep that unless the search ended.
    std::lock_guard lock(mu_);
    if (row_.state == v1::SESSION_STATE_PAUSED &&
        row.state != v1::SESSION_STATE_DONE) {
      row.state = v1::SESSION_STATE_PAUSED;
    }
  }
  const auto store_start = std::chrono::steady_clock::now();
  const absl::Status stored =
      store_->CommitStep(row, step,
                         snapshot ? std::optional<std::string_view>(*snapshot)
                                  : std::optional<std::string_view>());
  if (ctx.metrics) {
    const auto store_end = std::chrono::steady_clock::now();
    ctx.metrics->Record(
        deferred ? "redo_record" : "snapshot",
        std::chrono::duration<double>(store_start - snapshot_start).count());
    ctx.metrics->Record(
        "store_commit",
        std::chrono::duration<double>(store_end - store_start).count(),
        !stored.ok());
  }
  if (const absl::Status &s = stored; !s.ok()) {
    spdlog::error("session {}: step {} not committed: {}", id_, sequence,
                  std::string(s.message()));
    absl::Status back = RollBack();
    stop_planning();
    if (!back.ok()) {
      spdlog::error("session {}: rollback failed: {}", id_,
                    std::string(back.message()));
    }
    return absl::UnavailableError(fmt::format(
        "the step could not be stored ({}); nothing changed, resend it",
        std::string(s.message())));
  }

  committed = true;
  {
    std::lock_guard redo_lock(redo_mu_);
    redo_limit_seconds_ = ctx.redo_limit_seconds;
    if (deferred) {
      redo_log_.emplace_back(sequence, step.planning_seconds);
    } else {
      redo_log_.clear();
    }
  }
  std::lock_guard lock(mu_);
  planning_ = false;
  row_ = row;
  FinishStepLocked(reply, measurement->objects.size(), *result);
  return reply;
}

absl::StatusOr<v1::Belief> ServerSession::Belief(bool include_png,
                                                 bool include_log_odds,
                                                 int png_scale) const {
  v1::Belief b;
  {
    std::lock_guard lock(mu_);
    if (belief_.grid().rows() == 0) {
      return absl::FailedPreconditionError(fmt::format(
          "session {} is closed; its belief is gone (the step log is kept)",
          id_));
    }
    b = belief_;
  }
  if (!include_log_odds)
    b.mutable_grid()->clear_log_odds();
  if (include_png) {
    auto png = RenderBeliefPng(b, png_scale);
    if (!png.ok())
      return png.status();
    b.mutable_grid()->set_png(*std::move(png));
  }
  return b;
}

// Callers hold row_write_mu_ and mu_.
absl::Status ServerSession::SetState(v1::SessionState state,
                                     v1::SessionOutcome outcome) {
  StoredSession row = row_;
  row.state = state;
  if (outcome != v1::SESSION_OUTCOME_UNSPECIFIED)
    row.outcome = outcome;
  row.updated_at = UnixNow();
  if (absl::Status s = store_->UpdateSession(row); !s.ok())
    return s;
  row_ = row;
  v1::SessionEvent event;
  event.set_kind(v1::SessionEvent::KIND_STATE_CHANGED);
  *event.mutable_session() = DescribeLocked();
  PublishLocked(std::move(event));
  return absl::OkStatus();
}

absl::StatusOr<v1::Session> ServerSession::Pause() {
  std::lock_guard row_lock(row_write_mu_);
  std::lock_guard lock(mu_);
  if (row_.state == v1::SESSION_STATE_CLOSED ||
      row_.state == v1::SESSION_STATE_DONE) {
    return absl::FailedPreconditionError(
        fmt::format("session {} has ended", id_));
  }
  if (row_.state != v1::SESSION_STATE_PAUSED) {
    if (absl::Status s =
            SetState(v1::SESSION_STATE_PAUSED, v1::SESSION_OUTCOME_UNSPECIFIED);
        !s.ok()) {
      return s;
    }
  }
  return DescribeLocked();
}

absl::StatusOr<v1::Session> ServerSession::Resume() {
  std::lock_guard row_lock(row_write_mu_);
  std::lock_guard lock(mu_);
  if (row_.state == v1::SESSION_STATE_CLOSED ||
      row_.state == v1::SESSION_STATE_DONE) {
    return absl::FailedPreconditionError(
        fmt::format("session {} has ended", id_));
  }
  if (row_.state == v1::SESSION_STATE_PAUSED) {
    if (absl::Status s = SetState(v1::SESSION_STATE_WAITING,
                                  v1::SESSION_OUTCOME_UNSPECIFIED);
        !s.ok()) {
      return s;
    }
  }
  return DescribeLocked();
}

absl::StatusOr<v1::Session> ServerSession::Close() {
  std::lock_guard step_lock(step_mu_); // after any step in flight
  std::unique_lock<std::mutex> domain_lock(domain_mu_, std::defer_lock);
  LockDomain(domain_lock);
  {
    std::lock_guard row_lock(row_write_mu_);
    std::lock_guard lock(mu_);
    if (row_.state == v1::SESSION_STATE_CLOSED)
      return DescribeLocked();
    const v1::SessionOutcome outcome = row_.state == v1::SESSION_STATE_DONE
                                           ? v1::SESSION_OUTCOME_UNSPECIFIED
                                           : v1::SESSION_OUTCOME_CLOSED;
    if (absl::Status s = SetState(v1::SESSION_STATE_CLOSED, outcome); !s.ok())
      return s;
    belief_.Clear();
  }
  domain_.reset();
  if (absl::Status s = store_->DropSnapshot(id_); !s.ok()) {
    spdlog::warn("session {}: snapshot not dropped: {}", id_,
                 std::string(s.message()));
  }
  return Describe();
}

absl::StatusOr<v1::Session> ServerSession::Override(const v1::Action &action) {
  std::lock_guard step_lock(step_mu_);
  std::unique_lock<std::mutex> domain_lock(domain_mu_, std::defer_lock);
  LockDomain(domain_lock);
  std::lock_guard row_lock(row_write_mu_);
  std::lock_guard lock(mu_);
  if (row_.state == v1::SESSION_STATE_CLOSED ||
      row_.state == v1::SESSION_STATE_DONE) {
    return absl::FailedPreconditionError(
        fmt::format("session {} has ended", id_));
  }
  auto target = OverrideFromProto(action, *domain_);
  if (!target.ok())
    return target.status();
  v1::Action stored = action;
  stored.clear_action_id();
  stored.clear_done();
  stored.clear_overridden();
  StoredSession row = row_;
  row.pending_override = stored.SerializeAsString();
  if (absl::Status s = store_->UpdateSession(row); !s.ok())
    return s;
  row_ = row;
  return DescribeLocked();
}

} // namespace ferret::server
