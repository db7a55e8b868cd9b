// SessionRegistry: every session of this server by id, creation (with request-id idempotency
// and admission limits), lookup with access checks, listing with paging, and restoring all
// sessions from the store at start-up.
//
// On a shared store (replicas, session_store.h) the registry holds only the sessions this
// replica serves: nothing is restored at start; a lookup of a session not held here takes it
// over from the store (SessionStore::Acquire, then ServerSession::Restore, one at a time) and
// drops a copy whose session another replica took; a new session is written and released at
// once, so that the replica its id routes to (x-ferret-session) takes it at its first call.
//
// A closed session is kept as its listing only (Closed): what ListSessions, the metrics and
// eviction read, made at the close in a few allocations. A call that needs the session itself
// (GetSession, a resent step, a watch) gets it read back from the store, as a restart would
// (ServerSession::Restore of a closed row: one row and the last step). A closed ServerSession,
// little as it keeps, is ~4.7 KB in dozens of allocations made over its life among other
// sessions' trees, whose freed pages it keeps resident (~10 KB of RSS each).
//
// Thread-safety: all methods may be called concurrently; sessions are shared with the RPCs
// using them (a closed session stays valid for a call that still holds it).
#pragma once

#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <memory_resource>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "ferret/v1/session.pb.h"
#include "server/auth/authenticator.h"
#include "server/convert/input_limits.h"
#include "server/session/server_session.h"
#include "server/store/session_store.h"
#include "world/mapped_resource.h"

namespace ferret::server {

struct RegistryLimits {
  int max_sessions = 1024;                    // sessions not closed
  std::uint64_t max_node_budget = 4'000'000;  // per session (PlannerOptions.node_budget)
  int max_threads_per_session = 2;            // PlannerOptions.threads
  std::uint32_t max_particles = 100'000;
  // Recorded histories per session, all search threads together (PlannerOptions
  // .history_budget_bytes x threads); a session that names no budget gets its share of this.
  std::uint64_t max_history_bytes = std::uint64_t{1} << 30;
  // Seconds a restart may spend re-executing one session's steps; a session that needs more
  // is failed (ServerSession::Restore) rather than delaying every other one.
  double restore_limit_seconds = 60.0;
  // Sessions restored at once at start (RestoreAll); 0: one per core.
  int restore_threads = 0;
  // What CreateSession and Step accept (input_limits.h).
  InputLimits input;
  // A closed session stays in memory (GetSession, ListSessions with include_closed) this long
  // after its close, then only in the store.
  double evict_closed_after_seconds = 600.0;
};

class SessionRegistry {
 public:
  // `store` is borrowed.
  SessionRegistry(SessionStore* store, RegistryLimits limits, PerceptionSetup perception = {});

  // Reads every session back (open ones with their last snapshot; one that cannot be restored
  // comes back failed, ServerSession::Restore), several at once (RegistryLimits::
  // restore_threads), registered in the store's order. Returns how many.
  absl::StatusOr<int> RestoreAll();

  // INVALID_ARGUMENT for a bad config or request id, RESOURCE_EXHAUSTED naming the limit,
  // ALREADY_EXISTS for a reused request id with another config.
  absl::StatusOr<std::shared_ptr<ServerSession>> Create(const Principal& who,
                                                        const v1::CreateSessionRequest& request);
  // NOT_FOUND, or PERMISSION_DENIED when `who` may not touch it; on a shared store also
  // UNAVAILABLE while another replica holds it, or when its restore failed.
  absl::StatusOr<std::shared_ptr<ServerSession>> Find(const Principal& who, const std::string& id);
  // Whether this server still serves session `id` found before: always on a store of its own;
  // on a shared one until another replica took it over (a copy found before is stale then).
  bool Serves(const std::string& id) const { return store_->Holds(id); }
  // The sessions `who` may see, oldest first, one page: page_size of them, fewer when they
  // would pass 4 MiB (at least one).
  absl::StatusOr<v1::ListSessionsResponse> List(const Principal& who,
                                                const v1::ListSessionsRequest& request) const;

  // Session `id` was closed (ServerSession::Close): from now on it is kept as its listing.
  // A call still holding the session keeps it as it is.
  void Closed(const std::string& id) ABSL_LOCKS_EXCLUDED(mu_);

  // The sessions held whole: every one but the closed ones kept as listings.
  std::vector<std::shared_ptr<ServerSession>> All() const;
  // Sessions in memory (closed ones until evicted) by planner and state.
  std::map<std::pair<v1::PlannerKind, v1::SessionState>, int> Census() const;
  // Sessions not closed: all of them, or those `who` may see.
  int open_sessions(const Principal* who = nullptr) const;

 private:
  // A closed session as the registry keeps it (Closed). Its strings live in the registry's
  // pool, as do the containers' nodes.
  struct ClosedListing {
    explicit ClosedListing(std::pmr::memory_resource* memory)
        : id(memory), owner(memory), request_id(memory), session(memory) {}
    std::pmr::string id;
    std::pmr::string owner;
    std::pmr::string request_id;
    double closed_at = 0.0;
    v1::PlannerKind planner = v1::PLANNER_KIND_UNSPECIFIED;
    std::pmr::string session;  // its ferret.v1.Session at the close, serialized
  };
  // One session in memory: held whole (`live`) or as its listing (`closed`), never both. Not
  // copied: a copy's strings would leave the pool.
  struct Listed {
    Listed() = default;
    Listed(const Listed&) = delete;
    Listed& operator=(const Listed&) = delete;

    std::shared_ptr<ServerSession> live;
    std::optional<ClosedListing> closed;

    std::string_view id() const { return live ? std::string_view(live->id()) : closed->id; }
    std::string_view owner() const {
      return live ? std::string_view(live->owner()) : closed->owner;
    }
    std::string_view request_id() const {
      return live ? std::string_view(live->request_id()) : closed->request_id;
    }
    bool is_closed() const { return closed.has_value() || live->closed(); }
    std::optional<double> closed_at() const {
      return live ? live->closed_at() : std::optional<double>(closed->closed_at);
    }
    v1::Session Describe() const;
  };
  using Order = std::pmr::list<Listed>;
  // Maps keyed by id (or owner and request id) looked up with any string.
  struct ByView {
    using is_transparent = void;
    bool operator()(std::string_view a, std::string_view b) const { return a < b; }
  };
  static std::string RequestKey(std::string_view owner, std::string_view request_id);

  // `listed` becomes the listing of its closed session.
  void MakeListingLocked(Listed& listed) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A listed closed session read back from the store.
  absl::StatusOr<std::shared_ptr<ServerSession>> Reopen(const std::string& id) const;
  // NOT_FOUND for a session this server does not hold, saying why (evicted, never restored,
  // none).
  absl::Status NotHeld(const std::string& id) const ABSL_LOCKS_EXCLUDED(mu_);

  // Drops the sessions closed more than evict_closed_after_seconds ago (checked at Create
  // and after a restore).
  void EvictClosedLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Shared store: `id` from the store, restored and registered (Find).
  absl::StatusOr<std::shared_ptr<ServerSession>> TakeOver(const Principal& who,
                                                          const std::string& id)
      ABSL_LOCKS_EXCLUDED(mu_, takeover_mu_);
  // Create's admission and the new session (`config_bytes`: the completed config).
  absl::StatusOr<std::shared_ptr<ServerSession>> CreateLocked(
      const Principal& who, const v1::CreateSessionRequest& request, const v1::SessionConfig& given,
      std::string config_bytes) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Listed, as a listing when it is closed (a restored closed session).
  void RegisterLocked(std::shared_ptr<ServerSession> s) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void ForgetLocked(Order::iterator it) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A CreateSession repeated with `existing`'s request id: the same session, or why not.
  static absl::StatusOr<std::shared_ptr<ServerSession>> SameRequest(
      std::shared_ptr<ServerSession> existing, const v1::CreateSessionRequest& request,
      const v1::SessionConfig& completed);

  SessionStore* const store_;
  const RegistryLimits limits_;
  const PerceptionSetup perception_;
  absl::Mutex takeover_mu_ ABSL_ACQUIRED_BEFORE(mu_);  // one take-over at a time
  mutable absl::Mutex mu_;                             // readers share it
  // What the registry keeps lives in a pool of its own mapped blocks (world::MappedResource):
  // records made while sessions run, which in malloc's heaps kept the pages of the sessions'
  // freed memory resident. Allocated from only with mu_ held exclusively.
  world::MappedResource upstream_;
  std::pmr::unsynchronized_pool_resource pool_{&upstream_};
  Order in_order_ ABSL_GUARDED_BY(mu_){&pool_};  // creation order
  std::pmr::map<std::pmr::string, Order::iterator, ByView> by_id_ ABSL_GUARDED_BY(mu_){&pool_};
  // RequestKey(owner, request id) -> session id, for the sessions listed here; the store
  // answers for the others (SessionStore::FindRequest).
  std::pmr::map<std::pmr::string, std::pmr::string, ByView> by_request_ ABSL_GUARDED_BY(mu_){
      &pool_};
};

}  // namespace ferret::server
