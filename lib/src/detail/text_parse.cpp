#include "detail/text_parse.hpp"
