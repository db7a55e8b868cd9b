#include "server/session/server_session.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "server/convert/action_convert.h"
#include "server/convert/belief_convert.h"
#include "server/convert/belief_picture.h"
#include "server/session/step_record.h"

namespace ferret::server {

namespace os = planner::object_search;

ServerSession::ServerSession(StoredSession row, std::shared_ptr<const v1::SessionConfig> config,
                             std::unique_ptr<const DomainConfig> domain, SessionStore* store,
                             PerceptionSetup setup)
    : id_(row.id),
      owner_(row.owner),
      request_id_(row.request_id),
      created_at_(row.created_at),
      config_(std::move(config)),
      domain_config_(std::move(domain)),
      store_(store),
      perception_setup_(std::move(setup)),
      row_(std::move(row)) {}

absl::StatusOr<std::unique_ptr<ServerSession>> ServerSession::Create(StoredSession row,
                                                                     SessionStore* store,
                                                                     const PerceptionSetup& setup) {
  v1::SessionConfig config;
  if (!config.ParseFromString(row.config)) return absl::InternalError("unparsable config");
  // The registry checked it against the server's limits.
  auto domain = FromProto(config, InputLimits::Restored());
  if (!domain.ok()) return domain.status();
  auto search = os::SearchSession::Create(domain->workspace, domain->options, row.seed);
  if (!search.ok()) return search.status();
  auto perception = MakePerception(config, *domain, setup);
  if (!perception.ok()) return perception.status();
  if (absl::Status s = store->CreateSession(row); !s.ok()) return s;
  std::unique_ptr<ServerSession> session(new ServerSession(
      std::move(row), std::make_shared<const v1::SessionConfig>(std::move(config)),
      std::make_unique<const DomainConfig>(*std::move(domain)), store, setup));
  absl::MutexLock domain_lock(&session->domain_mu_);
  session->domain_ = *std::move(search);
  session->perception_ = *std::move(perception);
  absl::MutexLock lock(&session->mu_);
  session->RefreshBeliefLocked();
  return session;
}

ServerSession::~ServerSession() {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(
      +[](int* pending) { return *pending == 0; }, &pending_writes_));
}

void ServerSession::RefreshBeliefLocked() {
  if (!domain_) return;
  belief_ = ToProto(*domain_);
  belief_.set_session_id(id_);
  belief_.set_sequence(row_.next_sequence - 1);
}

v1::Session ServerSession::DescribeLocked() const {
  v1::Session s;
  s.set_id(id_);
  *s.mutable_config() = ConfigLocked();
  s.set_state(planning_ ? v1::SESSION_STATE_PLANNING : static_cast<v1::SessionState>(row_.state));
  s.set_outcome(static_cast<v1::SessionOutcome>(row_.outcome));
  s.set_seed(row_.seed);
  s.set_next_sequence(row_.next_sequence);
  s.set_steps(row_.steps);
  s.set_objects(row_.state == v1::SESSION_STATE_CLOSED
                    ? closed_belief_.objects()
                    : static_cast<std::uint32_t>(belief_.objects_size()));
  s.set_created_at(row_.created_at);
  s.set_updated_at(row_.updated_at);
  s.set_owner(owner_);
  if (last_action_.kind_case() != v1::Action::KIND_NOT_SET) {
    *s.mutable_last_action() = last_action_;
  } else if (!closed_action_.empty()) {
    s.mutable_last_action()->ParseFromString(closed_action_);
  }
  s.set_failure(row_.failure);
  return s;
}

v1::SessionConfig ServerSession::ConfigLocked() const {
  if (config_) return *config_;
  v1::SessionConfig c;
  c.ParseFromString(row_.config);
  return c;
}

v1::SessionConfig ServerSession::config() const {
  absl::MutexLock lock(&mu_);
  return ConfigLocked();
}

v1::Session ServerSession::Describe() const {
  absl::MutexLock lock(&mu_);
  return DescribeLocked();
}

v1::SessionState ServerSession::state() const {
  absl::MutexLock lock(&mu_);
  return planning_ ? v1::SESSION_STATE_PLANNING : static_cast<v1::SessionState>(row_.state);
}

absl::Status ServerSession::EndedLocked() const {
  if (row_.state == v1::SESSION_STATE_FAILED) {
    return absl::FailedPreconditionError(
        fmt::format("session {} failed to restore: {}", id_, row_.failure));
  }
  if (row_.state == v1::SESSION_STATE_CLOSED || row_.state == v1::SESSION_STATE_DONE) {
    return absl::FailedPreconditionError(fmt::format("session {} has ended", id_));
  }
  return absl::OkStatus();
}

std::optional<double> ServerSession::closed_at() const {
  absl::MutexLock lock(&mu_);
  if (row_.state != v1::SESSION_STATE_CLOSED) return std::nullopt;
  return row_.updated_at;
}

bool ServerSession::closed() const {
  absl::MutexLock lock(&mu_);
  return row_.state == v1::SESSION_STATE_CLOSED;
}

std::uint64_t ServerSession::next_sequence() const {
  absl::MutexLock lock(&mu_);
  return row_.next_sequence;
}

std::uint64_t ServerSession::WaitEvents(std::uint64_t after, std::chrono::milliseconds timeout,
                                        std::vector<v1::SessionEvent>* out) const {
  return events_.Wait(after, timeout, out);
}

void ServerSession::WakeWatchers() const { events_.Wake(); }

v1::SessionEvent ServerSession::SnapshotEvent() const {
  absl::MutexLock lock(&mu_);
  v1::SessionEvent e;
  e.set_kind(v1::SessionEvent::KIND_SNAPSHOT);
  *e.mutable_session() = DescribeLocked();
  if (last_reply_) {
    *e.mutable_step() = *last_reply_;
  } else if (!closed_reply_.empty()) {
    e.mutable_step()->ParseFromString(closed_reply_);
  }
  double best = closed_belief_.best_target_probability();
  for (const auto& o : belief_.objects()) best = std::max(best, o.target_probability());
  e.set_best_target_probability(best);
  return e;
}

void ServerSession::LockDomain() {
  domain_waiters_.fetch_add(1);
  domain_mu_.Lock();
  domain_waiters_.fetch_sub(1);
}

absl::StatusOr<v1::Belief> ServerSession::Belief(bool include_png, bool include_log_odds,
                                                 int png_scale) const {
  v1::Belief b;
  v1::Action last_action;
  std::shared_ptr<const v1::SessionConfig> config;  // Close may drop the session's own
  {
    absl::MutexLock lock(&mu_);
    if (belief_.grid().rows() == 0 || !config_) {
      return absl::FailedPreconditionError(
          fmt::format("session {} is closed; its belief is gone (the step log is kept)", id_));
    }
    b = belief_;
    last_action = last_action_;
    config = config_;
  }
  if (include_png) {
    // Drawn with the levels' log-odds (they mark the cells without a surface).
    auto png = RenderBeliefPicture(b, config->workspace(), last_action, png_scale);
    if (!png.ok()) return png.status();
    b.mutable_grid()->set_png(*std::move(png));
  }
  if (!include_log_odds) {
    b.mutable_grid()->clear_log_odds();
    for (v1::GridLevel& level : *b.mutable_grid()->mutable_levels()) level.clear_log_odds();
  }
  return b;
}

absl::Status ServerSession::SetState(v1::SessionState state, v1::SessionOutcome outcome) {
  StoredSession row = row_;
  row.state = state;
  if (outcome != v1::SESSION_OUTCOME_UNSPECIFIED) row.outcome = outcome;
  row.updated_at = UnixNow();
  if (absl::Status s = store_->UpdateSession(row); !s.ok()) return s;
  row_ = row;
  v1::SessionEvent event;
  event.set_kind(v1::SessionEvent::KIND_STATE_CHANGED);
  *event.mutable_session() = DescribeLocked();
  event.mutable_session()->clear_config();  // in the watch's first event (service.proto)
  events_.Publish(std::move(event));
  return absl::OkStatus();
}

absl::StatusOr<v1::Session> ServerSession::Pause() {
  absl::MutexLock row_lock(&row_write_mu_);
  absl::MutexLock lock(&mu_);
  if (absl::Status s = EndedLocked(); !s.ok()) return s;
  if (row_.state != v1::SESSION_STATE_PAUSED) {
    if (absl::Status s = SetState(v1::SESSION_STATE_PAUSED, v1::SESSION_OUTCOME_UNSPECIFIED);
        !s.ok()) {
      return s;
    }
  }
  return DescribeLocked();
}

absl::StatusOr<v1::Session> ServerSession::Resume() {
  absl::MutexLock row_lock(&row_write_mu_);
  absl::MutexLock lock(&mu_);
  if (absl::Status s = EndedLocked(); !s.ok()) return s;
  if (row_.state == v1::SESSION_STATE_PAUSED) {
    if (absl::Status s = SetState(v1::SESSION_STATE_WAITING, v1::SESSION_OUTCOME_UNSPECIFIED);
        !s.ok()) {
      return s;
    }
  }
  return DescribeLocked();
}

absl::StatusOr<v1::Session> ServerSession::Close() {
  // A step in flight is cancelled (its search ends at its next check) and completes first.
  closing_.store(true);
  absl::MutexLock step_lock(&step_mu_);
  closing_.store(false);
  {
    const DomainLock domain_lock(*this);
    {
      absl::MutexLock row_lock(&row_write_mu_);
      absl::MutexLock lock(&mu_);
      if (row_.state == v1::SESSION_STATE_CLOSED) return DescribeLocked();
      const v1::SessionOutcome outcome = row_.state == v1::SESSION_STATE_DONE
                                             ? v1::SESSION_OUTCOME_UNSPECIFIED
                                             : v1::SESSION_OUTCOME_CLOSED;
      // The last reply's, as a restore takes it; before the close event, which describes the
      // session with it.
      if (last_reply_) closed_belief_ = last_reply_->belief();
      if (absl::Status s = SetState(v1::SESSION_STATE_CLOSED, outcome); !s.ok()) return s;
      // A closed session stays listed until evicted (evict_closed_after_seconds) but keeps
      // only what describes it. Clear() would keep a message's memory for reuse: swapped out.
      v1::Belief().Swap(&belief_);
      if (last_action_.kind_case() != v1::Action::KIND_NOT_SET) {
        last_action_.SerializeToString(&closed_action_);
        v1::Action().Swap(&last_action_);
      }
      if (last_reply_) {
        last_reply_->SerializeToString(&closed_reply_);
        last_reply_.reset();
      }
      events_.KeepLast(kEventsKeptWhenClosed);
      config_.reset();  // row_.config has it
      domain_config_.reset();
    }
    domain_.reset();
    perception_.reset();  // a sensor session's fused map and tracks: most of its memory
    if (absl::Status s = store_->DropSnapshot(id_); !s.ok()) {
      spdlog::warn("session {}: snapshot not dropped: {}", id_, std::string(s.message()));
    }
  }
  return Describe();
}

absl::StatusOr<v1::Session> ServerSession::Override(const v1::Action& action) {
  absl::MutexLock step_lock(&step_mu_);
  const DomainLock domain_lock(*this);
  absl::MutexLock row_lock(&row_write_mu_);
  absl::MutexLock lock(&mu_);
  if (absl::Status s = EndedLocked(); !s.ok()) return s;
  auto target = OverrideFromProto(action, *domain_);
  if (!target.ok()) return target.status();
  v1::Action stored = action;
  stored.clear_action_id();
  stored.clear_done();
  stored.clear_overridden();
  StoredSession row = row_;
  row.pending_override = stored.SerializeAsString();
  if (absl::Status s = store_->UpdateSession(row); !s.ok()) return s;
  row_ = row;
  return DescribeLocked();
}

}  // namespace ferret::server
