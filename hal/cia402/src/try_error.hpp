// ASLPD_TRY(expr): return the master's Error of `expr` unless it is kNone: the early exit
// of the bring-up and set-up code (one definition for every room; no exceptions, no cost
// beyond the compare).
#pragma once

#include "aslpd/cia402/cia402_hal.hpp"

#define ASLPD_TRY(expr)                                                         \
  do {                                                                          \
    if (const ::aslpd::cia402::Error e_ = (expr); e_ != ::aslpd::cia402::Error::kNone) \
      return e_;                                                                \
  } while (0)
