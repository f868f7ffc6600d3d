#include "rpc/plans_service.h"

#include "absl/status/statusor.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "rpc/offload.h"
#include "rpc/progress_reactor.h"

namespace covplan::rpc {
namespace {

class PlansService final : public v1::Plans::CallbackService {
 public:
  explicit PlansService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreatePlan(grpc::CallbackServerContext* ctx, const v1::CreatePlanRequest* req,
                                       v1::Plan* resp) override {
    return Offload(env_, ctx, "CreatePlan", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.CreatePlan(rc, *req); });
  }
  grpc::ServerWriteReactor<v1::PlanProgress>* StreamPlan(grpc::CallbackServerContext* ctx,
                                                         const v1::CreatePlanRequest* req) override {
    return new ProgressReactor<v1::PlanProgress>(
        env_, ctx, "StreamPlan",
        [this, request = *req](const RequestContext& rc, const auto& report) -> absl::StatusOr<v1::PlanProgress> {
          absl::StatusOr<v1::Plan> plan = env_.backend.CreatePlan(rc, request, report);
          if (!plan.ok()) return plan.status();
          v1::PlanProgress last;
          last.set_stage("done");
          last.set_fraction(1);
          *last.mutable_plan() = std::move(*plan);
          return last;
        });
  }

 private:
  Env& env_;
};

}  // namespace

std::unique_ptr<grpc::Service> NewPlansService(Env& env) { return std::make_unique<PlansService>(env); }

}  // namespace covplan::rpc
