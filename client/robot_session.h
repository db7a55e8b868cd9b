// RobotSession: the robot's side of one ferret session over the Connect stream.
//
//   auto session = RobotSession::Create(*stub, config, options);   // or Attach(id)
//   while (true) {
//     auto reply = (*session)->Step(observation);                  // sense -> step
//     if (!reply.ok()) ...;                                          // a clear status
//     execute(reply->action());                                      // -> execute
//     if (reply->action().done()) break;
//   }
//
// Sequence numbers are kept here. When the stream breaks (server restart, network) Step
// reconnects with backoff, re-attaches and resends the same sequence number: the server
// returns its stored answer if it had already stepped, so a step is never taken twice.
// Per-message errors from the server come back as statuses with the documented codes.
//
// Depends only on ferret::v1::Ferret::StubInterface, so robot code can be tested with the
// generated MockFerretStub. Thread-safety: one Step at a time.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "client/connection.h"
#include "ferret/v1/service.grpc.pb.h"

namespace ferret::client {

class StepWatchdog;

struct RobotSessionOptions {
  ConnectionOptions connection;  // only the token is used here (the stub has the channel)
  // A step that takes longer than this (planning + transport) is cancelled and retried on a
  // new stream; 0 = the step's planning budget plus 30 s.
  double step_timeout_seconds = 0.0;
  // Per Step. With the backoff below, 16 attempts wait ~56 s in all: a step rides out a server
  // restart that long (16 sensor sessions at 1 s budgets take ~18 s to restore on 2 cores,
  // and their robots used 8-9 attempts).
  int max_reconnects = 16;
  double reconnect_backoff = 0.1;  // seconds, doubled per attempt, at most 5 s
};

class RobotSession {
 public:
  // Creates the session and attaches, both resent after breaks (UNAVAILABLE) like a step. The
  // create carries `request_id`, or a random one when it is empty, so that a resend returns the
  // session a lost answer had created.
  static absl::StatusOr<std::unique_ptr<RobotSession>> Create(
      v1::Ferret::StubInterface* stub, const v1::SessionConfig& config,
      const RobotSessionOptions& options = {}, const std::string& request_id = "");
  // Attaches to an existing session and continues at its next sequence number.
  static absl::StatusOr<std::unique_ptr<RobotSession>> Attach(
      v1::Ferret::StubInterface* stub, const std::string& session_id,
      const RobotSessionOptions& options = {});
  ~RobotSession();

  // Sends `observation` with the next sequence number and returns the server's reply. The
  // stub is borrowed and must outlive the session.
  absl::StatusOr<v1::StepReply> Step(const v1::Observation& observation,
                                     const v1::PlanningBudget& budget = {});

  const std::string& id() const { return id_; }
  // The session as the last attach reported it.
  const v1::Session& session() const { return session_; }
  std::uint64_t next_sequence() const { return next_sequence_; }
  int reconnects() const { return reconnects_; }
  // The next Step uses `sequence`: for a robot process that kept its own count across a
  // restart of its own and attached anew (resending its unanswered observation gets the stored
  // answer; the server checks the number as always).
  void ResumeAt(std::uint64_t sequence) { next_sequence_ = sequence; }

  // Test hook for lost answers: sends the next observation, waits until the server's answer
  // has arrived, throws it away and drops the stream, as a connection cut just before the
  // answer reached the robot would. The next Step resends the same sequence number.
  absl::Status SendAndDrop(const v1::Observation& observation,
                           const v1::PlanningBudget& budget = {});

 private:
  RobotSession(v1::Ferret::StubInterface* stub, std::string id, RobotSessionOptions options);
  absl::Status Open();  // a new stream, attached
  void Drop();
  // One attempt on the current stream; UNAVAILABLE when the transport broke.
  absl::StatusOr<v1::StepReply> Exchange(const v1::RobotMessage& message, double timeout);

  v1::Ferret::StubInterface* stub_;
  std::string id_;
  RobotSessionOptions options_;
  v1::Session session_;
  std::uint64_t next_sequence_ = 1;
  int reconnects_ = 0;
  std::unique_ptr<StepWatchdog> watchdog_;  // one thread per session, armed per step
  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<grpc::ClientReaderWriterInterface<v1::RobotMessage, v1::ServerMessage>> stream_;
};

// A ferret status from a StepError of the Connect stream (its code and message; ABORTED
// messages name the expected sequence).
absl::Status FromStepError(const v1::StepError& error);

}  // namespace ferret::client
