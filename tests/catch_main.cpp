// The one Catch2 main shared by every test executable.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

// Catch returns the number of failed assertions (capped at 255), so a run with a few failures could exit with a
// code that means something else to a caller; every failure is exit code 1.
int main(int argc, char* argv[]) { return Catch::Session().run(argc, argv) == 0 ? 0 : 1; }
