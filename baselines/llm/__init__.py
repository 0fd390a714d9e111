"""LLM baseline: a chat model proposes the controls of each trial from the task in words and per-trial feedback.

The paper's LLM baseline (Gemini 2.5 Pro, paper section 7 and appendix C), rebuilt over any
OpenAI-compatible chat-completions endpoint (hosted APIs, vLLM, llama.cpp's server, Ollama) with the
official ``openai`` client. One file per part, each readable on its own:

* :mod:`~baselines.llm.config`: :class:`LLMConfig`, read from ``PHYPLAN_LLM_*`` / ``OPENAI_*``, and the
  registry's availability check;
* :mod:`~baselines.llm.prompt`: the task in words (the first message), the per-trial feedback
  (:func:`miss_report`) and the reply format; ``python -m baselines.llm.prompt`` prints a prompt;
* :mod:`~baselines.llm.replies`: turning a reply into an action, or a :class:`ReplyError` to send back;
* :mod:`~baselines.llm.client`: one chat completion, with retries and backoff of transient HTTP failures;
* :mod:`~baselines.llm.agent`: :class:`LLMAgent` (``llm``) and :class:`LLMToolsAgent` (``llm-tools``).

Nothing is imported here, so the registry's availability check (``baselines.llm.config``) needs
neither ``openai`` nor the simulator. See ``docs/llm.md``.
"""
