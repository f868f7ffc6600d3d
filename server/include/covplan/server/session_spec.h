// A live session's definition, checked and completed: the defaults of its timing, speed and
// report fields filled in, every field range-checked with an InvalidArgument that names it, and
// the parameters the core needs (the dynamics' LiveParams, the setpoints' SetpointRules) read
// from it. Sessions call it on creation, on restore and on every update of a mutable field.
//
//   v1::CreateSessionRequest spec = request;
//   if (absl::Status s = ResolveSessionSpec(spec); !s.ok()) return s;
//   absl::StatusOr<LiveParams> live = LiveParamsOf(spec);
#ifndef COVPLAN_SERVER_SESSION_SPEC_H_
#define COVPLAN_SERVER_SESSION_SPEC_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/coverage/live_coverage.h"
#include "covplan/coverage/setpoint_tracker.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

// The dynamics' steps one frame may take (time_scale / rate_hz / dt), and those times the agents.
inline constexpr double kMaxStepsPerFrame = 10000;
inline constexpr double kMaxAgentStepsPerFrame = 200000;
inline constexpr int kMaxSessionAgents = 1024;

// Fills the defaults in place (rate_hz 10, time_scale 1, lost_after_s 2, max_speed 2 m/s,
// report_tolerance 0.5 m, hold_after_s 0.5, track_tolerance 1.5 m, filter_time_s 0.25) and checks
// every field but the region, the density and the strategy's parameters.
absl::Status ResolveSessionSpec(v1::CreateSessionRequest& spec);

// `field` names the agent in messages ("agents[3]", "join").
absl::Status CheckAgentSpec(const v1::AgentSpec& agent, const std::string& field);
absl::Status CheckAgentId(const std::string& id, const std::string& field);

// The strategy and gains (sectorial or sectorial-cbf only).
absl::StatusOr<LiveParams> LiveParamsOf(const v1::CreateSessionRequest& spec);
SetpointRules SetpointRulesOf(const v1::CreateSessionRequest& spec);
// Metres: the session's free space is the region shrunk by its largest robot.
double FreeSpaceRadius(const v1::CreateSessionRequest& spec);
// The least distance between two agents' setpoints: 2 x FreeSpaceRadius + parameters.separation
// (default 0.1 m).
double SetpointSeparation(const v1::CreateSessionRequest& spec);

}  // namespace covplan

#endif  // COVPLAN_SERVER_SESSION_SPEC_H_
