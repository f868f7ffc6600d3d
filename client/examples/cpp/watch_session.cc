// A C++ client of covplan-server written against the generated stubs alone (covplan::proto):
// uploads a region, starts a session of N agents, watches F frames and prints, per frame, the
// tick, the imbalance and every agent's setpoint, one JSON line each.
//
//   build/client/examples/cpp/covplan_watch_example 127.0.0.1:50051 examples/yard.geojson 4 10
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>

#include "covplan/v1/covplan.grpc.pb.h"

namespace v1 = covplan::v1;

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: " << argv[0] << " HOST:PORT REGION.geojson AGENTS FRAMES\n";
    return 2;
  }
  // A server that restarts takes a moment to listen again: the channel reconnects with a backoff
  // (0.25 s, doubling to 5 s), and each call waits for it (wait_for_ready) within its deadline
  // instead of failing UNAVAILABLE at once.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 250);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 5000);
  auto channel = grpc::CreateCustomChannel(argv[1], grpc::InsecureChannelCredentials(), args);
  const auto ready = [](grpc::ClientContext* ctx, int seconds) {
    ctx->set_wait_for_ready(true);
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
  };
  auto regions = v1::Regions::NewStub(channel);
  auto sessions = v1::Sessions::NewStub(channel);
  std::ifstream in(argv[2]);
  std::stringstream text;
  text << in.rdbuf();

  grpc::ClientContext upload_ctx;
  ready(&upload_ctx, 60);
  v1::CreateRegionRequest upload;
  upload.set_geojson(text.str());
  v1::Region region;
  if (grpc::Status s = regions->CreateRegion(&upload_ctx, upload, &region); !s.ok()) {
    std::cerr << "CreateRegion: " << s.error_message() << "\n";
    return 1;
  }
  v1::CreateSessionRequest create;
  create.set_region_id(region.id());
  for (int i = 0; i < std::stoi(argv[3]); ++i) create.add_agents()->set_id("a" + std::to_string(i + 1));
  create.set_rate_hz(20);
  grpc::ClientContext create_ctx;
  ready(&create_ctx, 60);
  v1::Session session;
  if (grpc::Status s = sessions->CreateSession(&create_ctx, create, &session); !s.ok()) {
    std::cerr << "CreateSession: " << s.error_message() << "\n";
    return 1;
  }
  grpc::ClientContext watch_ctx;
  ready(&watch_ctx, 600);
  v1::WatchSessionRequest watch;
  watch.set_id(session.id());
  auto reader = sessions->WatchSession(&watch_ctx, watch);
  v1::Frame frame;
  int frames = 0;
  while (frames < std::stoi(argv[4]) && reader->Read(&frame)) {
    ++frames;
    std::cout << "{\"tick\": " << frame.tick() << ", \"imbalance\": " << frame.imbalance() << ", \"agents\": [";
    for (int i = 0; i < frame.agents_size(); ++i) {
      const v1::AgentState& a = frame.agents(i);
      std::cout << (i ? ", " : "") << "{\"id\": \"" << a.id() << "\", \"x\": " << a.position().x()
                << ", \"y\": " << a.position().y() << "}";
    }
    std::cout << "]}\n";
  }
  watch_ctx.TryCancel();
  reader->Finish();
  grpc::ClientContext delete_ctx;
  ready(&delete_ctx, 60);
  v1::DeleteRequest del;
  del.set_id(session.id());
  google::protobuf::Empty empty;
  sessions->DeleteSession(&delete_ctx, del, &empty);
  return frames == std::stoi(argv[4]) ? 0 : 1;
}
