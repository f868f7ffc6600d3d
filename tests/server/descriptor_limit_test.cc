// The REST connection cap fitted to the descriptor limit: raised where it may be, the cap lowered
// where it cannot be, nothing said where nothing changed.
#include "covplan/server/descriptor_limit.h"

#include <sys/resource.h>

#include <algorithm>

#include <gtest/gtest.h>

namespace covplan {
namespace {

TEST(DescriptorLimitTest, RaisesTheSoftLimitWhereTheHardOneAllows) {
  const DescriptorFit fit = FitDescriptors(20000, 1024, 1048576);
  EXPECT_EQ(fit.max_connections, 20000);
  EXPECT_EQ(fit.soft_limit, 20000 + kDescriptorReserve);
  EXPECT_TRUE(fit.raised);
  EXPECT_EQ(fit.message, "descriptor limit raised from 1024 to 21024 for --max-http-connections 20000");
}

TEST(DescriptorLimitTest, LowersTheCapWhereTheLimitCannotHoldIt) {
  DescriptorFit fit = FitDescriptors(20000, 1024, 1024);  // ulimit -n 1024
  EXPECT_EQ(fit.max_connections, 512);                    // half kept for the rest
  EXPECT_FALSE(fit.raised);
  EXPECT_NE(fit.message.find("REST takes 512 connections and answers 503 past them"), std::string::npos) << fit.message;
  fit = FitDescriptors(20000, 20000, 20000);
  EXPECT_EQ(fit.max_connections, 20000 - kDescriptorReserve);
  fit = FitDescriptors(20000, 4096, 10000);  // raised as far as it goes, and still short
  EXPECT_EQ(fit.soft_limit, 10000);
  EXPECT_EQ(fit.max_connections, 10000 - kDescriptorReserve);
  EXPECT_NE(fit.message.find("the limit is 10000"), std::string::npos) << fit.message;
  EXPECT_EQ(FitDescriptors(20000, 1, 1).max_connections, 1);
}

TEST(DescriptorLimitTest, SaysNothingWhereTheLimitHoldsTheCap) {
  const DescriptorFit fit = FitDescriptors(100, 4096, 4096);
  EXPECT_EQ(fit.max_connections, 100);
  EXPECT_EQ(fit.soft_limit, 4096);
  EXPECT_FALSE(fit.raised);
  EXPECT_TRUE(fit.message.empty()) << fit.message;
}

// The process's own limit: after the fit it holds the cap and the reserve, or the cap was lowered.
TEST(DescriptorLimitTest, TheProcessLimitHoldsTheFittedCap) {
  const DescriptorFit fit = FitDescriptorLimit(2000);
  EXPECT_GE(fit.soft_limit, fit.max_connections + std::min<int64_t>(kDescriptorReserve, fit.soft_limit / 2));
  rlimit limit{};
  ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &limit), 0);
  EXPECT_EQ(static_cast<int64_t>(limit.rlim_cur), fit.soft_limit);
}

}  // namespace
}  // namespace covplan
