#!/bin/sh
# An evaluator that dies before answering anything.
exit 1
