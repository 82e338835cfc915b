"""The toy MDPs of the paper's appendix, each a Gymnasium env with its experiment runner.

- `fibonacci`  (App. B):   predicting the next Fibonacci item, with and without s_{t-1};
- `polynomial` (App. C.1): a linear policy that needs the previous state for zero error;
- `newton`     (App. C.2): the previous velocity as the "prompt" for the acceleration.
"""
