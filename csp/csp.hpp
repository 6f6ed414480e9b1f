// csp/csp.hpp: the whole runtime: processes, channels, ALT, PAR, timers, links, buffers.
#pragma once

#include "csp/alt.hpp"
#include "csp/buffer.hpp"
#include "csp/channel.hpp"
#include "csp/codec.hpp"
#include "csp/kernel.hpp"
#include "csp/link.hpp"
#include "csp/par.hpp"
#include "csp/process.hpp"
#include "csp/time.hpp"
#include "csp/trace.hpp"
