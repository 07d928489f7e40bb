// Helper for the LD_PRELOAD test: two saves of a profile to argv[1] (the
// second also keeps the first as PATH.prev).
#include <cstdio>

#include "profile_fixture.hpp"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  std::vector<unsigned char> scratch;
  std::string err;
  for (int g = 1; g <= 2; ++g) {
    if (!aslpd::profile::save_profile(argv[1], aslpd::profile::testing::make_header(g, 100),
                                      aslpd::profile::testing::make_samples(g, 100), scratch, err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      return 1;
    }
  }
  return 0;
}
