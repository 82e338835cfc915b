"""Solutions to notebook 04's exercises."""
import torch

from ha3c_teach.course.exercises import nb04 as exercises


# Exercise A.  The colleague's target reads agent.fixed_encoder, the copy the actor and critic read now.  The target
# critic was trained on the inputs of the previous period, so everything in the target reads the copy of the encoder
# from before that period, sigma^T (agent.fixed_encoder_target): both zs and zsa.  The rest is eq. 3 already: the
# target networks, a' clamped to [-1, 1], the smaller head, clipped to [Q_min, Q_max], discounted and masked.  A test
# against a freshly built agent would not have caught it: there the two copies are still equal.
def my_target(agent, reward, next_window, not_done, noise):
    with torch.no_grad():
        s_next = next_window[:, -1]                                        # s_{t+1}: the window's last state (B, d)
        enc = agent.fixed_encoder_target                                    # sigma^T
        zs = enc.zs(next_window)
        a_next = (agent.actor_target(s_next, zs) + noise).clamp(-1, 1)
        q = agent.critic_target(s_next, a_next, enc.zsa(zs, a_next), zs)    # (B, 2)
        q = q.min(dim=1, keepdim=True).values.clamp(agent.q_min, agent.q_max)
        return reward + not_done * agent.cfg.gamma * q


# Exercise B.  Per element the loss is 0.5 x^2 for x = |delta| below the threshold k, and k x above.  Its derivative is
# x below and k above: at x = k both are k, so the gradient is continuous, while the loss jumps from 0.5 k^2 to k^2.
# The usual Huber loss subtracts 0.5 k^2 above k to make the loss continuous too; that offset is a constant, whose
# gradient is 0, so the optimiser sees exactly the same gradients with or without it: TD7 can leave it out.
def huber_grad(td, threshold):
    return torch.where(td < threshold, td, torch.full_like(td, threshold))


statements = {"loss continuous at the threshold": False, "gradient continuous at the threshold": True,
              "offset changes the gradient": False}


def check():
    return [exercises.check_td_target(my_target), exercises.check_huber_gradient(huber_grad, statements)]


if __name__ == "__main__":
    check()
