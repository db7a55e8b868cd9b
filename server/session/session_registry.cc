#include "server/session/session_registry.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <random>
#include <thread>

#include <fmt/format.h>
#include <google/protobuf/util/message_differencer.h>
#include <spdlog/spdlog.h>

namespace ferret::server {
namespace {

std::string NewSessionId() {
  // 96 random bits: unguessable enough that ids need no other protection than the token
  // checks, URL-safe and short enough for a terminal.
  static thread_local std::random_device device;
  const std::uint64_t a = (static_cast<std::uint64_t>(device()) << 32) ^ device();
  return fmt::format("s-{:016x}{:08x}", a, device());
}

std::uint64_t NewSeed() {
  static thread_local std::random_device device;
  std::uint64_t seed = 0;
  while (seed == 0) seed = (static_cast<std::uint64_t>(device()) << 32) ^ device();
  return seed;
}

}  // namespace

SessionRegistry::SessionRegistry(SessionStore* store, RegistryLimits limits,
                                 PerceptionSetup perception)
    : store_(store), limits_(limits), perception_(std::move(perception)) {}

absl::StatusOr<int> SessionRegistry::RestoreAll() {
  // Replicas take their sessions over one by one, when calls for them arrive (Find).
  if (store_->shared()) return 0;
  auto rows = store_->LoadSessions();
  if (!rows.ok()) return rows.status();
  // Sessions are independent: restored side by side (re-executing a sensor session's frames
  // is perception and search, a core's work each), then registered in the store's order.
  std::vector<std::string> ids;
  for (const StoredSession& row : *rows) ids.push_back(row.id);
  std::vector<absl::StatusOr<std::unique_ptr<ServerSession>>> restored(rows->size());
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t i = next++; i < rows->size(); i = next++) {
      restored[i] = ServerSession::Restore(std::move((*rows)[i]), store_, perception_,
                                           limits_.restore_limit_seconds);
    }
  };
  const int cores = limits_.restore_threads > 0
                        ? limits_.restore_threads
                        : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> helpers;
  for (int t = 1; t < std::min<int>(cores, static_cast<int>(rows->size())); ++t) {
    helpers.emplace_back(work);
  }
  work();
  for (std::thread& t : helpers) t.join();
  int n = 0;
  for (std::size_t i = 0; i < restored.size(); ++i) {
    if (!restored[i].ok()) {
      // One damaged session must not keep the others from serving; it stays in the store.
      spdlog::error("session {} not restored: {}", ids[i],
                    std::string(restored[i].status().message()));
      continue;
    }
    absl::MutexLock lock(&mu_);
    RegisterLocked(*std::move(restored[i]));
    ++n;
  }
  absl::MutexLock lock(&mu_);
  EvictClosedLocked();
  return n;
}

absl::StatusOr<std::shared_ptr<ServerSession>> SessionRegistry::Create(
    const Principal& who, const v1::CreateSessionRequest& request) {
  if (request.request_id().size() > 128) {
    return absl::InvalidArgumentError("request_id is longer than 128 bytes");
  }
  const v1::SessionConfig& given = request.config();
  auto domain = FromProto(given, limits_.input);
  if (!domain.ok()) return domain.status();
  const v1::PlannerOptions& p = given.planner_options();
  if (domain->options.pomcp.node_budget > limits_.max_node_budget) {
    return absl::ResourceExhaustedError(
        fmt::format("limit max_node_budget = {}: planner_options.node_budget = {} asks for more "
                    "tree memory than a session may hold",
                    limits_.max_node_budget, domain->options.pomcp.node_budget));
  }
  if (domain->options.pomcp.threads > limits_.max_threads_per_session) {
    return absl::ResourceExhaustedError(
        fmt::format("limit max_threads_per_session = {}: planner_options.threads = {}",
                    limits_.max_threads_per_session, p.threads()));
  }
  if (static_cast<std::uint32_t>(domain->options.pomcp.particles) > limits_.max_particles) {
    return absl::ResourceExhaustedError(
        fmt::format("limit max_particles = {}: planner_options.particles = {}",
                    limits_.max_particles, p.particles()));
  }
  planner::PomcpOptions& pomcp = domain->options.pomcp;
  const auto threads = static_cast<std::uint64_t>(pomcp.threads);
  if (p.history_budget_bytes() == 0) {
    pomcp.trajectory_budget_bytes = static_cast<std::size_t>(std::min<std::uint64_t>(
        pomcp.trajectory_budget_bytes, limits_.max_history_bytes / threads));
  } else if (p.history_budget_bytes() * threads > limits_.max_history_bytes) {
    return absl::ResourceExhaustedError(fmt::format(
        "limit max_history_bytes = {}: planner_options.history_budget_bytes = {} x {} threads",
        limits_.max_history_bytes, p.history_budget_bytes(), threads));
  }
  const v1::SessionConfig completed = Complete(given, *domain);
  std::string config_bytes;
  completed.SerializeToString(&config_bytes);

  if (request.request_id().empty()) {
    absl::MutexLock lock(&mu_);
    return CreateLocked(who, request, given, std::move(config_bytes));
  }
  // A request id seen before: the session it made (SameRequest), found here or in the store.
  const std::string key = RequestKey(who.name, request.request_id());
  std::string made;  // that session's id
  {
    absl::MutexLock lock(&mu_);
    auto it = by_request_.find(key);
    if (it != by_request_.end()) {
      const Listed& listed = *by_id_.at(it->second);
      if (listed.live) return SameRequest(listed.live, request, completed);
      made = it->second;  // closed: read back below
    }
  }
  if (made.empty()) {
    auto row = store_->FindRequest(who.name, request.request_id());
    if (!row.ok()) return row.status();
    absl::MutexLock lock(&mu_);
    if (auto it = by_request_.find(key); it != by_request_.end()) {
      made = it->second;  // made meanwhile by a call with the same request id
    } else if (!row->has_value()) {
      return CreateLocked(who, request, given, std::move(config_bytes));
    } else if (store_->shared()) {
      made = (*row)->id;  // released at its creation, or held by another replica
    } else if ((*row)->state == v1::SESSION_STATE_CLOSED) {
      return absl::FailedPreconditionError(fmt::format(
          "request_id '{}' created session {}, closed since and evicted from memory (its "
          "step log is in the store)",
          request.request_id(), (*row)->id));
    } else {
      return absl::FailedPreconditionError(
          fmt::format("request_id '{}' created session {}, which this server does not serve "
                      "(its restore at start failed: see the server's log)",
                      request.request_id(), (*row)->id));
    }
  }
  auto existing = Find(who, made);
  if (!existing.ok()) return existing.status();
  return SameRequest(*std::move(existing), request, completed);
}

absl::StatusOr<std::shared_ptr<ServerSession>> SessionRegistry::CreateLocked(
    const Principal& who, const v1::CreateSessionRequest& request, const v1::SessionConfig& given,
    std::string config_bytes) {
  EvictClosedLocked();
  int open = 0;
  for (const Listed& s : in_order_) open += s.is_closed() ? 0 : 1;
  if (open >= limits_.max_sessions) {
    return absl::ResourceExhaustedError(
        fmt::format("limit max_sessions = {} reached: close sessions or raise the limit",
                    limits_.max_sessions));
  }
  StoredSession row;
  row.id = NewSessionId();
  row.owner = who.name;
  row.request_id = request.request_id();
  row.seed = given.seed() != 0 ? given.seed() : NewSeed();
  row.config = std::move(config_bytes);
  row.state = v1::SESSION_STATE_WAITING;
  row.created_at =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  row.updated_at = row.created_at;
  auto session = ServerSession::Create(std::move(row), store_, perception_);
  if (!session.ok()) return session.status();
  std::shared_ptr<ServerSession> s = *std::move(session);
  if (store_->shared()) {
    // The replica the session's id routes to takes it over at its first call (cheap: nothing
    // to re-execute yet); a repeated request finds it in the store.
    store_->Release(s->id());
    return s;
  }
  RegisterLocked(s);
  return s;
}

absl::StatusOr<std::shared_ptr<ServerSession>> SessionRegistry::SameRequest(
    std::shared_ptr<ServerSession> existing, const v1::CreateSessionRequest& request,
    const v1::SessionConfig& completed) {
  const v1::SessionConfig& given = request.config();
  v1::SessionConfig a = existing->config(), b = completed;
  a.clear_seed();
  b.clear_seed();
  if (given.seed() != 0 && given.seed() != existing->Describe().seed()) {
    return absl::AlreadyExistsError(
        fmt::format("request_id '{}' created session {} with another seed", request.request_id(),
                    existing->id()));
  }
  // Compared as messages: the serialized order of a map (labels) varies between equal ones.
  if (!google::protobuf::util::MessageDifferencer::Equals(a, b)) {
    return absl::AlreadyExistsError(
        fmt::format("request_id '{}' created session {} with another config", request.request_id(),
                    existing->id()));
  }
  return existing;
}

v1::Session SessionRegistry::Listed::Describe() const {
  if (live) return live->Describe();
  v1::Session s;
  s.ParseFromArray(closed->session.data(), static_cast<int>(closed->session.size()));
  return s;
}

std::string SessionRegistry::RequestKey(std::string_view owner, std::string_view request_id) {
  std::string key(owner);
  key.push_back('\0');  // owners are names from the token file: no NUL in them
  key.append(request_id);
  return key;
}

void SessionRegistry::MakeListingLocked(Listed& listed) {
  const ServerSession& s = *listed.live;
  ClosedListing& listing = listed.closed.emplace(&pool_);
  listing.id = s.id();
  listing.owner = s.owner();
  listing.request_id = s.request_id();
  listing.closed_at = s.closed_at().value_or(0.0);
  const v1::Session described = s.Describe();
  listing.planner = described.config().planner();
  listing.session.resize(described.ByteSizeLong());
  described.SerializeToArray(listing.session.data(), static_cast<int>(listing.session.size()));
  listed.live.reset();
}

absl::StatusOr<std::shared_ptr<ServerSession>> SessionRegistry::Reopen(
    const std::string& id) const {
  auto row = store_->LoadSession(id);
  if (!row.ok()) return row.status();
  auto restored =
      ServerSession::Restore(*std::move(row), store_, perception_, limits_.restore_limit_seconds);
  if (!restored.ok()) return restored.status();
  return std::shared_ptr<ServerSession>(*std::move(restored));
}

absl::Status SessionRegistry::NotHeld(const std::string& id) const {
  absl::Status none = absl::NotFoundError(fmt::format("no session '{}'", id.substr(0, 64)));
  if (id.size() > 128) return none;
  auto row = store_->LoadSession(id);
  if (!row.ok()) return row.status().code() == absl::StatusCode::kNotFound ? none : row.status();
  if (row->state == v1::SESSION_STATE_CLOSED) {
    return absl::NotFoundError(
        fmt::format("session '{}' was closed more than {} s ago and is no longer in memory (its "
                    "step log is in the store)",
                    id, limits_.evict_closed_after_seconds));
  }
  return absl::NotFoundError(fmt::format(
      "session '{}' is in the store but not served: its restore at start failed (see the "
      "server's log)",
      id));
}

void SessionRegistry::RegisterLocked(std::shared_ptr<ServerSession> s) {
  // Registered again (a session taken over anew): the new copy replaces the stale entry.
  if (auto old = by_id_.find(s->id()); old != by_id_.end()) ForgetLocked(old->second);
  const bool closed = s->closed();
  Listed& listed = in_order_.emplace_back();
  listed.live = std::move(s);
  if (closed) MakeListingLocked(listed);
  const auto it = std::prev(in_order_.end());
  by_id_.emplace(listed.id(), it);
  if (!listed.request_id().empty()) {
    by_request_.insert_or_assign(
        std::pmr::string(RequestKey(listed.owner(), listed.request_id()), &pool_),
        std::pmr::string(listed.id(), &pool_));
  }
}

void SessionRegistry::Closed(const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto it = by_id_.find(id);
  if (it == by_id_.end()) return;
  Listed& listed = *it->second;
  if (listed.live && listed.live->closed()) MakeListingLocked(listed);
}

void SessionRegistry::ForgetLocked(Order::iterator it) {
  if (!it->request_id().empty()) {
    auto request = by_request_.find(RequestKey(it->owner(), it->request_id()));
    if (request != by_request_.end() && request->second == it->id()) by_request_.erase(request);
  }
  by_id_.erase(by_id_.find(it->id()));
  in_order_.erase(it);
}

absl::StatusOr<std::shared_ptr<ServerSession>> SessionRegistry::Find(const Principal& who,
                                                                     const std::string& id) {
  enum class Next { kReopen, kNotHeld, kTakeOver } next = Next::kTakeOver;
  {
    absl::ReaderMutexLock lock(&mu_);
    auto it = by_id_.find(id);
    if (it != by_id_.end() && store_->Holds(id)) {
      const Listed& listed = *it->second;
      if (absl::Status s = Authenticator::CheckAccess(who, listed.owner()); !s.ok()) return s;
      if (listed.live) return listed.live;
      next = Next::kReopen;
    } else if (!store_->shared()) {
      next = Next::kNotHeld;
    }
  }
  // Outside the lock: each reads the store.
  switch (next) {
    case Next::kReopen:  // a closed session's listing: its row and last step
      return Reopen(id);
    case Next::kNotHeld:
      return NotHeld(id);
    case Next::kTakeOver:
      break;
  }
  return TakeOver(who, id);
}

absl::StatusOr<std::shared_ptr<ServerSession>> SessionRegistry::TakeOver(const Principal& who,
                                                                         const std::string& id) {
  if (id.size() > 128) return absl::NotFoundError(fmt::format("no session '{}'", id.substr(0, 64)));
  absl::MutexLock one(&takeover_mu_);
  bool listed_closed = false;
  {
    absl::MutexLock lock(&mu_);
    auto it = by_id_.find(id);
    if (it != by_id_.end() && store_->Holds(id)) {  // taken over by a call before this one
      const Listed& listed = *it->second;
      if (absl::Status s = Authenticator::CheckAccess(who, listed.owner()); !s.ok()) return s;
      if (listed.live) return listed.live;
      listed_closed = true;
    } else if (it != by_id_.end()) {
      // Another replica took it since: this copy is stale (calls holding it fail their
      // writes).
      ForgetLocked(it->second);
    }
  }
  if (listed_closed) return Reopen(id);
  auto row = store_->Acquire(id);
  if (!row.ok()) return row.status();
  if (absl::Status s = Authenticator::CheckAccess(who, row->owner); !s.ok()) {
    store_->Release(id);
    return s;
  }
  auto restored =
      ServerSession::Restore(*std::move(row), store_, perception_, limits_.restore_limit_seconds);
  if (!restored.ok()) {
    store_->Release(id);
    return absl::UnavailableError(fmt::format("session {} could not be taken over: {}", id,
                                              std::string(restored.status().message())));
  }
  std::shared_ptr<ServerSession> s = *std::move(restored);
  absl::MutexLock lock(&mu_);
  RegisterLocked(s);
  return s;
}

void SessionRegistry::EvictClosedLocked() {
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  for (auto it = in_order_.begin(); it != in_order_.end();) {
    const std::optional<double> closed = it->closed_at();
    const auto here = it++;
    if (closed && now - *closed >= limits_.evict_closed_after_seconds) ForgetLocked(here);
  }
}

// Bytes of sessions one ListSessions page holds at most (beyond its first session).
constexpr std::size_t kListPageBytes = std::size_t{4} << 20;

absl::StatusOr<v1::ListSessionsResponse> SessionRegistry::List(
    const Principal& who, const v1::ListSessionsRequest& request) const {
  if (request.page_size() > 1000) {
    return absl::InvalidArgumentError(
        fmt::format("page_size = {}, at most 1000", request.page_size()));
  }
  const std::size_t page = request.page_size() == 0 ? 50 : request.page_size();
  absl::ReaderMutexLock lock(&mu_);
  auto i = in_order_.begin();
  if (!request.page_token().empty()) {
    // The token is the id of the last session of the previous page.
    auto it = by_id_.find(request.page_token());
    if (it == by_id_.end()) {
      return absl::InvalidArgumentError("page_token does not come from ListSessions");
    }
    i = std::next(it->second);
  }
  const auto visible = [&](const Listed& s) {
    return Authenticator::CheckAccess(who, s.owner()).ok() &&
           (request.include_closed() || !s.is_closed());
  };
  v1::ListSessionsResponse out;
  std::size_t bytes = 0;
  std::string_view last;  // the last session looked at
  for (; i != in_order_.end() && static_cast<std::size_t>(out.sessions_size()) < page; ++i) {
    if (!visible(*i)) {
      last = i->id();
      continue;
    }
    v1::Session described = i->Describe();
    // A page ends before it outgrows kListPageBytes (configs carry target images), so that
    // the answer always fits a message; it holds one session at least.
    const std::size_t size = described.ByteSizeLong();
    if (out.sessions_size() > 0 && bytes + size > kListPageBytes) break;
    bytes += size;
    *out.add_sessions() = std::move(described);
    last = i->id();
  }
  // More visible sessions after this page?
  if (std::any_of(i, in_order_.end(), visible)) out.set_next_page_token(std::string(last));
  return out;
}

std::vector<std::shared_ptr<ServerSession>> SessionRegistry::All() const {
  absl::ReaderMutexLock lock(&mu_);
  std::vector<std::shared_ptr<ServerSession>> out;
  for (const Listed& s : in_order_) {
    if (s.live) out.push_back(s.live);
  }
  return out;
}

std::map<std::pair<v1::PlannerKind, v1::SessionState>, int> SessionRegistry::Census() const {
  absl::ReaderMutexLock lock(&mu_);
  std::map<std::pair<v1::PlannerKind, v1::SessionState>, int> out;
  for (const Listed& s : in_order_) {
    if (s.closed) {
      ++out[{s.closed->planner, v1::SESSION_STATE_CLOSED}];
    } else {
      ++out[{s.live->config().planner(), s.live->state()}];
    }
  }
  return out;
}

int SessionRegistry::open_sessions(const Principal* who) const {
  absl::ReaderMutexLock lock(&mu_);
  int n = 0;
  for (const Listed& s : in_order_) {
    if (who != nullptr && !Authenticator::CheckAccess(*who, s.owner()).ok()) continue;
    n += s.is_closed() ? 0 : 1;
  }
  return n;
}

}  // namespace ferret::server
